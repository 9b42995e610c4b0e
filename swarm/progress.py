"""The progress bar of long work: tqdm on stderr, silent unless enabled (default: when
stderr is a terminal). The engine counts swimmers with it, the optimizer generations."""

from __future__ import annotations

import sys


class Progress:
    """Progress(total, desc, enabled, unit="swimmer"): update(n), note(text), close()."""

    def __init__(self, total: int, desc: str, enabled: bool | None, unit: str = "swimmer"):
        self.bar = None
        if enabled is None:
            enabled = sys.stderr.isatty()
        if enabled:
            from tqdm import tqdm

            self.bar = tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, dynamic_ncols=True)

    def update(self, n: int):
        if self.bar is not None:
            self.bar.update(n)

    def note(self, text: str):
        """A short status after the bar (e.g. the best score so far)."""
        if self.bar is not None:
            self.bar.set_postfix_str(text)

    def close(self, stopped_early: bool = False):
        """End the bar; `stopped_early` ends it where the work ended instead of at total."""
        if self.bar is not None:
            if stopped_early:
                self.bar.total = self.bar.n
                self.bar.refresh()
            self.bar.close()
