"""argparse value types shared by every command: each error names the option."""
from __future__ import annotations

import argparse
import math
from typing import Callable


def positive_float(name: str) -> Callable[[str], float]:
    """A finite number > 0, the error naming the option ``name``."""

    def parse(text: str) -> float:
        try:
            x = float(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be a number > 0, got {text!r}") from None
        if not (math.isfinite(x) and x > 0):
            raise argparse.ArgumentTypeError(f"{name} must be a finite number > 0, got {text!r}")
        return x

    return parse


def integer_at_least(name: str, minimum: int, maximum: int | None = None) -> Callable[[str], int]:
    """An integer in [minimum, maximum], the error naming the option ``name``."""
    rng = f">= {minimum}" if maximum is None else f"in {minimum}..{maximum}"

    def parse(text: str) -> int:
        try:
            n = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{name} must be an integer {rng}, got {text!r}") from None
        if n < minimum or (maximum is not None and n > maximum):
            raise argparse.ArgumentTypeError(f"{name} must be an integer {rng}, got {text!r}")
        return n

    return parse


def positive_int(name: str) -> Callable[[str], int]:
    """An integer >= 1, the error naming the option ``name``."""
    return integer_at_least(name, 1)
