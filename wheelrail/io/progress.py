"""A progress bar on stderr for long work (tqdm), shown only on runs longer than a second."""
from __future__ import annotations

import contextlib
import sys
from typing import Callable, Iterator

from tqdm import tqdm


@contextlib.contextmanager
def progress_bar(total: int, desc: str, enabled: bool = True) -> Iterator[Callable[[int], None]]:
    """Yield an ``advance(n)`` callable; the bar appears after 1 s (tqdm's delay)."""
    if not enabled:
        yield lambda n: None
        return
    with tqdm(total=total, desc=desc, unit="step", file=sys.stderr, delay=1.0, mininterval=0.25, leave=False) as bar:
        pending = 0

        def advance(n: int) -> None:
            nonlocal pending
            pending += n
            if pending >= 200:
                bar.update(pending)
                pending = 0

        yield advance
        if pending:
            bar.update(pending)
