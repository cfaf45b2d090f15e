"""The report's figures drawn while its later stages run.

A section that names the results it reads (``READS``: fields of :class:`~.stages.Results`) is
written, as soon as a stage has computed them all, by a forked process into a document of its
own, which draws the section's figures into a scratch folder, on a core the stages leave free (a
report served from the cache computes on one). :func:`~flexarm.compare.report.write` then takes those
files in place of drawing the figures again: the same section code on the same results, so the
same files. On Linux (fork) with more than one core; elsewhere, and for a figure a drawer did
not finish, the figure is drawn at the end with the others.
"""

import multiprocessing
import os
import signal
import sys
from pathlib import Path

from ..document import Document, made
from ..plots import save


class Drafts:
    """The figures of the sections of ``sections`` that name their ``READS``, drawn into
    ``folder`` (made here) as :meth:`offer` finds their results computed."""

    def __init__(self, plan, sections, folder):
        self.plan, self.folder = plan, Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        forks = sys.platform == "linux" and (os.cpu_count() or 1) > 1
        self.waiting = [s for s in sections if getattr(s, "READS", None)] if forks else []
        self.drawers = []

    def offer(self, results):
        """Start drawing the figures of every waiting section whose ``READS`` are all in
        ``results`` (a :class:`~.stages.Results`, its later fields None)."""
        for section in [s for s in self.waiting if all(getattr(results, f) is not None for f in s.READS)]:
            self.waiting.remove(section)
            drawer = multiprocessing.get_context("fork").Process(target=_draw, args=(section, self.plan, results,
                                                                                     self.folder), daemon=True)
            drawer.start()
            self.drawers.append(drawer)

    def files(self):
        """Wait for the drawers; the files they wrote, {file name: path}."""
        for drawer in self.drawers:
            drawer.join()
        return {p.name: p for p in sorted(self.folder.iterdir()) if not p.name.startswith(".")}

    def close(self):
        """Stop the drawers still running (an interrupted report)."""
        for drawer in self.drawers:
            if drawer.is_alive():
                drawer.terminate()
            drawer.join()


def _draw(section, plan, results, folder):
    """In a drawer: the section written into a document of its own, its figures saved into ``folder``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)            # Ctrl-C is the report's: it stops the drawers
    doc = Document("")
    section.write(doc, plan, results)
    for block in doc.blocks:
        if block[0] == "figure":
            fig = made(block[2])
            for suffix in block[4]:
                save(fig, folder / f"{block[1]}.{suffix}")
