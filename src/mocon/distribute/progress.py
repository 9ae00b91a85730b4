"""The one progress bar of a batch: jobs finished out of all, with how many are done, running, failed."""

from __future__ import annotations

import sys

from tqdm import tqdm

from mocon.distribute.job import DONE, Outcome


class BatchBar:
    """A tqdm bar over ``total`` jobs of which ``skipped`` were finished before this run."""

    def __init__(self, total: int, skipped: int = 0, desc: str = "batch", enabled: bool = True) -> None:
        self.counts = {"done": skipped, "running": 0, "failed": 0}
        self.bar = tqdm(total=total, initial=skipped, desc=desc, unit="job", disable=not enabled)
        self._show()

    def _show(self) -> None:
        self.bar.set_postfix(self.counts, refresh=True)

    def started(self) -> None:
        self.counts["running"] += 1
        self._show()

    def finished(self, outcome: Outcome) -> None:
        self.counts["running"] -= 1
        self.counts["done" if outcome.status == DONE else "failed"] += 1
        if outcome.status != DONE and not self.bar.disable:
            self.bar.write(f"{outcome.name}: failed: {outcome.error}", file=sys.stderr)
        self.bar.set_postfix(self.counts, refresh=False)
        self.bar.update(1)

    def close(self) -> None:
        self.bar.close()
