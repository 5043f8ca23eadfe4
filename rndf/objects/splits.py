"""The three instance splits, and the rule that only the evaluation reads the test split.

- train: demonstrations, NDF and energy training;
- val: every choice (the keypoint gate, checkpoint promotion, NDF validation during training,
  test-time settings sweeps, early stopping);
- test: read only by the evaluation (`rndf.evaluation`), and reported once.

`list_instances(..., "test")` raises unless the caller holds `reading_test_split()`, which only
the evaluation runner and the re-judging of its records enter, so a choice made on the test split
is an error rather than a habit.
"""

from __future__ import annotations

from contextlib import contextmanager
from contextvars import ContextVar

from rndf.errors import ConfigError, RndfError

SPLITS = ("train", "val", "test")

_TEST_READER: ContextVar[str | None] = ContextVar("holder_of_test_split", default=None)


def check_split(split: str) -> str:
    if split not in SPLITS:
        raise ConfigError(f"split '{split}' is not one of {', '.join(SPLITS)}")
    return split


@contextmanager
def reading_test_split(reader: str):
    """Allow reads of the test split inside this block; `reader` names who reads it (errors say)."""
    token = _TEST_READER.set(reader)
    try:
        yield
    finally:
        _TEST_READER.reset(token)


def holder_of_test_split() -> str | None:
    """Who holds `reading_test_split()` now (None: nobody may read the test split)."""
    return _TEST_READER.get()


def guard_split_read(split: str | None, what: str) -> None:
    """Raise if `split` is the test split and no evaluation holds `reading_test_split()`."""
    if split == "test" and _TEST_READER.get() is None:
        raise RndfError(f"{what}: the test split is read only by the evaluation (pipelines.evaluate); "
                        "make choices on split=val")


def split_counts(n: int | None, n_train: int, n_val: int, n_test: int, val_fraction: float = 0.1,
                 test_fraction: float = 0.2) -> dict[str, int]:
    """Sizes per split: the profile's, or a total `n` divided by the fractions (with n >= 3, at
    least one instance in val and in test; with n = 2, one train and one test)."""
    if n is None:
        return {"train": int(n_train), "val": int(n_val), "test": int(n_test)}
    if n < 1:
        raise ConfigError(f"n={n}: ask for at least one instance")
    if not (0 <= val_fraction and 0 <= test_fraction and val_fraction + test_fraction <= 1):
        raise ConfigError(f"objects.val_fraction={val_fraction}, test_fraction={test_fraction}: each in [0, 1], "
                          "together at most 1")
    n_te = 0 if n < 2 or test_fraction == 0 else max(1, round(n * test_fraction))
    n_va = 0 if n < 3 or val_fraction == 0 else max(1, round(n * val_fraction))
    n_va = min(n_va, n - n_te - (1 if n - n_te > 1 else 0))
    return {"train": n - n_te - n_va, "val": n_va, "test": n_te}


def split_of(i: int, counts: dict[str, int]) -> str:
    """The split of the i-th instance: the first counts['train'] are train, then val, then test."""
    if i < counts["train"]:
        return "train"
    return "val" if i < counts["train"] + counts["val"] else "test"
