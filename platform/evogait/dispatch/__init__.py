"""Dispatchers: where robot jobs run. ``ray_dispatcher`` is the only module that imports ray."""

from evogait.dispatch.base import Completed, Dispatcher, Executor
from evogait.dispatch.local import LocalDispatcher

__all__ = ["Completed", "Dispatcher", "Executor", "LocalDispatcher"]
