"""A report as a list of blocks (headings, paragraphs, tables, figures), written as one folder:
``index.md``, a standalone ``index.html`` (figures embedded), each figure as PNG (and SVG where
asked) and each table as CSV beside them. Every file is written whole or not at all.
"""

import base64
import html
import math
import multiprocessing
import os
import shutil
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from ..arm.files import atomic_path
from .plots import save


def cell(x, digits=4):
    """A table cell as text: numbers to ``digits`` significant digits, '-' where there is none."""
    if x is None or isinstance(x, float) and math.isnan(x):
        return "-"
    if isinstance(x, bool):
        return "yes" if x else "no"
    if isinstance(x, float):
        return f"{x:.{digits}g}"
    return str(x)


class Document:
    """Blocks added in reading order, then :meth:`write` to a folder.

    Each block is a tuple: ``("heading", level, text)``, ``("text", text)`` (Markdown with
    ``code`` and **bold** only), ``("table", name, df, columns)`` or ``("figure", name, fig,
    caption, formats)`` (``fig`` a Figure, or a callable that makes one: :func:`made`).
    """

    def __init__(self, title):
        self.title, self.blocks = title, []

    def heading(self, text, level=2):
        self.blocks.append(("heading", level, text))

    def text(self, text):
        self.blocks.append(("text", text))

    def table(self, name, df, columns=None):
        """A table shown inline (``columns``, default all) and written whole as ``name.csv``."""
        self.blocks.append(("table", name, df, [c for c in (columns or df.columns) if c in df]))

    def figure(self, name, fig, caption, formats=("png",)):
        """A matplotlib Figure written as ``name.png`` (shown, and embedded in the HTML) and in
        the other ``formats``; ``fig`` may be a callable of no arguments that makes it, called
        once where the figure is drawn (not for files drawn already, :meth:`write`'s ``drawn``)."""
        self.blocks.append(("figure", name, fig, caption, ("png",) + tuple(f for f in formats if f != "png")))

    def figure_files(self, folder):
        """Each figure block's figure (or what makes it, :func:`made`) and its files in ``folder``:
        [(fig, [path, ...]), ...], in order."""
        folder = Path(folder)
        return [(b[2], [folder / f"{b[1]}.{f}" for f in b[4]]) for b in self.blocks if b[0] == "figure"]

    def files(self):
        """The file names the report links to, in order."""
        out = []
        for block in self.blocks:
            if block[0] == "table":
                out.append(f"{block[1]}.csv")
            elif block[0] == "figure":
                out += [f"{block[1]}.{f}" for f in block[4]]
        return out

    def write(self, folder, drawn=None):
        """Write every figure and table, then ``index.md`` and ``index.html``; returns the folder.
        ``drawn``: figure files already drawn, {file name: path}, moved in instead of drawn."""
        folder = Path(folder)
        folder.mkdir(parents=True, exist_ok=True)
        drawn, jobs = drawn or {}, []
        for fig, paths in self.figure_files(folder):
            for path in paths:
                if path.name in drawn:
                    shutil.move(drawn[path.name], path)
            todo = [path for path in paths if path.name not in drawn]
            if todo:
                fig = made(fig)                                     # made once for all its formats
                jobs += [(fig, path) for path in todo]
        save_all(jobs)
        md, body = [f"# {self.title}", ""], [f"<h1>{html.escape(self.title)}</h1>"]
        for block in self.blocks:
            kind = block[0]
            if kind == "heading":
                _, level, text = block
                md += [f"{'#' * level} {text}", ""]
                body.append(f"<h{level}>{_inline(text)}</h{level}>")
            elif kind == "text":
                md += [block[1], ""]
                body.append(f"<p>{_inline(block[1])}</p>")
            elif kind == "table":
                _, name, df, columns = block
                with atomic_path(folder / f"{name}.csv") as tmp:
                    df.to_csv(tmp, index=False)
                rows = [[cell(x) for x in row] for row in df[columns].itertuples(index=False)]
                md += ["| " + " | ".join(columns) + " |", "|" + "---|" * len(columns)]
                md += ["| " + " | ".join(r) + " |" for r in rows]
                md += ["", f"Table: [{name}.csv]({name}.csv)", ""]
                head = "".join(f"<th>{html.escape(c)}</th>" for c in columns)
                cells = "".join("<tr>" + "".join(f"<td>{html.escape(x)}</td>" for x in r) + "</tr>" for r in rows)
                body.append(f'<table><thead><tr>{head}</tr></thead><tbody>{cells}</tbody></table>'
                            f'<p class="file">Table: <a href="{name}.csv">{name}.csv</a></p>')
            else:
                _, name, fig, caption, formats = block
                links = ", ".join(f"[{name}.{f}]({name}.{f})" for f in formats)
                md += [f"![{caption}]({name}.{formats[0]})", "", f"*{caption}* ({links})", ""]
                data = base64.b64encode((folder / f"{name}.png").read_bytes()).decode()
                body.append(f'<figure><img alt="{html.escape(caption)}" src="data:image/png;base64,{data}">'
                            f'<figcaption>{_inline(caption)} ('
                            + ", ".join(f'<a href="{name}.{f}">{name}.{f}</a>' for f in formats)
                            + ")</figcaption></figure>")
        with atomic_path(folder / "index.md") as tmp:
            tmp.write_text("\n".join(md))
        page = (f'<!DOCTYPE html>\n<html lang="en"><head><meta charset="utf-8"><title>{html.escape(self.title)}'
                f'</title><style>{STYLE}</style></head><body>\n' + "\n".join(body) + "\n</body></html>\n")
        with atomic_path(folder / "index.html") as tmp:
            tmp.write_text(page)
        return folder


#: The figures :func:`save_all` is writing, read by its forked workers (which inherit them).
_PENDING: list = []


def save_all(jobs):
    """Write each (Figure, path) of ``jobs``, on every core: matplotlib draws on one, and a
    report's figures are most of the time of a report whose runs are cached. On Linux the
    figures are drawn by forked processes, which have them in memory already; elsewhere (or
    one core, one figure) here, one after another. The files are the same either way."""
    workers = min(len(jobs), os.cpu_count() or 1)
    if sys.platform != "linux" or workers < 2:
        for fig, path in jobs:
            save(fig, path)
        return
    global _PENDING
    _PENDING = jobs
    try:
        # a process pool of futures: a worker that dies fails the write instead of hanging it
        with ProcessPoolExecutor(workers, mp_context=multiprocessing.get_context("fork")) as pool:
            list(pool.map(_save_pending, range(len(jobs))))
    finally:
        _PENDING = []


def _save_pending(i):
    fig, path = _PENDING[i]
    save(fig, path)


def made(fig):
    """A figure block's Figure: ``fig``, or what it makes if it is a callable."""
    return fig() if callable(fig) else fig


STYLE = ("body{font-family:sans-serif;max-width:75em;margin:2em auto;padding:0 1em;line-height:1.45}"
         "table{border-collapse:collapse;font-size:0.8em;margin:0.5em 0}td,th{border:1px solid #ccc;"
         "padding:0.15em 0.45em;text-align:right}th{background:#f0f0f0}img{max-width:100%}"
         "figure{margin:1em 0}figcaption,.file{font-size:0.85em;color:#444}code{background:#f4f4f4}")


def _inline(text):
    """The Markdown subset of the report's text (``code``, **bold**) as HTML."""
    out, parts = [], html.escape(text).split("`")
    for i, part in enumerate(parts):
        if i % 2:
            out.append(f"<code>{part}</code>")
        else:
            bold = part.split("**")
            out.append("".join(f"<b>{b}</b>" if j % 2 else b for j, b in enumerate(bold)))
    return "".join(out)
