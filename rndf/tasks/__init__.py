"""Relational tasks: which objects, how a demonstration places the child, and the success check."""

from rndf.tasks.spec import TaskSpec, load_task
from rndf.tasks.success import SuccessResult, check_success

__all__ = ["TaskSpec", "load_task", "SuccessResult", "check_success"]
