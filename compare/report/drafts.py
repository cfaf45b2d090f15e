"""The report's figures drawn while its later stages run.

A section that names the results it reads (``READS``: fields of :class:`~.stages.Results`) is
written, as soon as a stage has computed them all, into a document of its own, and its figures
are drawn into a scratch folder by a forked process, on a core the stages leave free (a report
served from the cache computes on one). :func:`~flexarm.compare.report.write` then takes those
files in place of drawing the figures again: the same section code on the same results, so the
same files. On Linux (fork) with more than one core; elsewhere, and for a figure a drawer did
not finish, the figure is drawn at the end with the others.
"""

import multiprocessing
import os
import sys
from pathlib import Path

from ..document import Document
from ..plots import save


class Drafts:
    """The figures of the sections of ``sections`` that name their ``READS``, drawn into
    ``folder`` (made here) as :meth:`offer` finds their results computed."""

    def __init__(self, plan, sections, folder):
        self.plan, self.folder = plan, Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        forks = sys.platform == "linux" and (os.cpu_count() or 1) > 1
        self.waiting = [s for s in sections if getattr(s, "READS", None)] if forks else []
        self.drawers, self.names = [], set()

    def offer(self, results):
        """Start drawing the figures of every waiting section whose ``READS`` are all in
        ``results`` (a :class:`~.stages.Results`, its later fields None)."""
        for section in [s for s in self.waiting if all(getattr(results, f) is not None for f in s.READS)]:
            self.waiting.remove(section)
            doc = Document("")
            section.write(doc, self.plan, results)
            jobs = [(b[2], self.folder / f"{b[1]}.{f}") for b in doc.blocks if b[0] == "figure" for f in b[4]]
            if jobs:
                drawer = multiprocessing.get_context("fork").Process(target=_draw, args=(jobs,), daemon=True)
                drawer.start()
                self.drawers.append(drawer)
                self.names |= {path.name for _, path in jobs}

    def files(self):
        """Wait for the drawers; the files they wrote, {file name: path}."""
        for drawer in self.drawers:
            drawer.join()
        return {name: self.folder / name for name in sorted(self.names) if (self.folder / name).is_file()}

    def close(self):
        """Stop the drawers still running (an interrupted report)."""
        for drawer in self.drawers:
            if drawer.is_alive():
                drawer.terminate()
            drawer.join()


def _draw(jobs):
    for fig, path in jobs:
        save(fig, path)
