"""The command line's progress bar on stderr, for the programs that run for seconds (a campaign,
the demo): stdout stays free for their one JSON object."""

from __future__ import annotations

import sys
from collections.abc import Callable


def progress_bar(label: str, quiet: bool = False) -> tuple[Callable[[float], None] | None, Callable[[], None]]:
    """A callback taking the fraction done (None when `quiet`), and what closes the bar."""
    if quiet:
        return None, lambda: None
    from tqdm import tqdm

    bar = tqdm(
        total=1000, desc=label, file=sys.stderr, leave=False, bar_format="{desc} {bar} {percentage:3.0f}% {elapsed}"
    )

    def update(fraction: float) -> None:
        bar.n = int(1000 * min(max(fraction, 0.0), 1.0))
        bar.refresh()

    return update, bar.close
