"""evogait: evolve modular robots grown from L-system grammars, with lifetime gait learning."""

__version__ = "0.1.0"
