"""evogait's worker side: MuJoCo models, batched rollouts and the learning job.

This is the only package that imports ``mujoco``; it never touches the database or the CLI.
"""
