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
import warnings
from pathlib import Path

from ..document import Document, made
from ..plots import save


#: Seconds :meth:`Drafts.files` waits for a drawer (a section's figures take a few); one still
#: running then is stopped, and its figures are drawn with the others.
DRAW_TIMEOUT = 300.0


def forks_beside(executor=None):
    """Whether a forked helper of the report can take a core its runs leave idle: on Linux
    (fork), with more than one core, and the runs not on an ``executor``'s machines (this
    process may then hold threads, which a fork does not take along safely)."""
    return sys.platform == "linux" and (os.cpu_count() or 1) > 1 and executor is None


class Drafts:
    """The figures of the sections of ``sections`` that name their ``READS``, drawn into
    ``folder`` (made here) as :meth:`offer` finds their results computed; none where no fork
    can be had beside the runs (:func:`forks_beside`)."""

    def __init__(self, plan, sections, folder, executor=None):
        self.plan, self.folder = plan, Path(folder)
        self.folder.mkdir(parents=True, exist_ok=True)
        self.waiting = [s for s in sections if getattr(s, "READS", None)] if forks_beside(executor) else []
        self.drawers = []

    def offer(self, results):
        """Start drawing the figures of every waiting section whose ``READS`` are all in
        ``results`` (a :class:`~.stages.Results`, its later fields None); a section whose drawer
        cannot be started (no process to be had) is drawn at the end."""
        context = multiprocessing.get_context("fork")
        for section in [s for s in self.waiting if all(getattr(results, f) is not None for f in s.READS)]:
            self.waiting.remove(section)
            receive, send = context.Pipe(duplex=False)
            drawer = context.Process(target=_draw, args=(section, self.plan, results, self.folder, send), daemon=True)
            try:
                drawer.start()
            except OSError:
                continue
            send.close()
            self.drawers.append((drawer, receive))

    def files(self):
        """Wait for the drawers (each at most :data:`DRAW_TIMEOUT`); the files they wrote,
        {file name: path}. The warnings their figures gave are given here, as drawing them here
        would."""
        for drawer, receive in self.drawers:
            drawer.join(DRAW_TIMEOUT)
            if drawer.is_alive():
                drawer.terminate()
                drawer.join()
            elif receive.poll():
                for message, category in receive.recv():
                    warnings.warn(message, category)
        return {p.name: p for p in sorted(self.folder.iterdir()) if not p.name.startswith(".")}

    def close(self):
        """Stop the drawers still running (an interrupted report)."""
        for drawer, _ in self.drawers:
            if drawer.is_alive():
                drawer.terminate()
            drawer.join()


def _draw(section, plan, results, folder, send):
    """In a drawer: the section written into a document of its own, its figures saved into
    ``folder``; the warnings they gave sent back as (message, category) pairs."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)            # Ctrl-C is the report's: it stops the drawers
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("default")
        doc = Document("")
        section.write(doc, plan, results)
        for fig, paths in doc.figure_files(folder):
            fig = made(fig)
            for path in paths:
                save(fig, path)
    send.send([(str(w.message), w.category) for w in caught])
