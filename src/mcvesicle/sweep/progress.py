"""Text of the sweep progress line (the command line prints it; this module prints nothing)."""

from __future__ import annotations

__all__ = ["format_progress"]


def format_progress(done: int, failed: int, remaining: int, width: int = 30) -> str:
    """A one-line bar, e.g. ``[#######.......]  4/12 runs: 3 done, 1 failed, 8 remaining``.

    ``#`` marks completed runs, ``x`` failed ones, ``.`` those still to do.
    """
    total = done + failed + remaining
    if total <= 0:
        return "[" + " " * width + "] no runs"
    n_done = round(width * done / total)
    n_failed = min(width - n_done, round(width * failed / total))
    if failed and not n_failed and n_done:
        n_done, n_failed = n_done - 1, 1
    bar = "#" * n_done + "x" * n_failed + "." * (width - n_done - n_failed)
    finished = done + failed
    return (f"[{bar}] {finished:>{len(str(total))}}/{total} runs: "
            f"{done} done, {failed} failed, {remaining} remaining")
