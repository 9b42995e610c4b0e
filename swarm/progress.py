"""The progress bar of long work, silent unless enabled. `progress=None` (the default of every
run) shows it when stderr is a terminal or inside a Jupyter notebook, True always, False
never. It is tqdm.auto's bar: a widget in a notebook (text there too where ipywidgets is
missing), text on stderr elsewhere. The engine counts swimmers with it, the optimizer
generations."""

from __future__ import annotations

import sys


def in_notebook() -> bool:
    """True inside a Jupyter kernel (the test tqdm.auto makes for its widget)."""
    ipython = sys.modules.get("IPython")
    shell = getattr(ipython, "get_ipython", lambda: None)() if ipython is not None else None
    return shell is not None and "IPKernelApp" in getattr(shell, "config", {})


def shown(enabled: bool | None) -> bool:
    """Whether a bar is shown: `enabled`, or for None, stderr a terminal or a notebook."""
    return bool(enabled) if enabled is not None else (sys.stderr.isatty() or in_notebook())


class Progress:
    """Progress(total, desc, enabled, unit="swimmer"): update(n), note(text), close()."""

    def __init__(self, total: int, desc: str, enabled: bool | None, unit: str = "swimmer"):
        self.bar = None
        if shown(enabled):
            from tqdm.auto import tqdm

            try:
                self.bar = tqdm(total=total, desc=desc, unit=unit, file=sys.stderr, dynamic_ncols=True)
            except ImportError:  # a notebook without ipywidgets: the widget cannot be drawn, the text can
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
