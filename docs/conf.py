"""Sphinx configuration of the affenv site (Sphinx, the furo theme, MyST Markdown: the stack
Gymnasium's site is built with). Build it with ``python -m sphinx -W -b html docs
docs/_build/html`` (warnings are errors; ``tests/test_docs.py`` runs the same build)."""

from __future__ import annotations

import shutil
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE / "_ext"))

from affenv import __version__  # noqa: E402

project = "affenv"
author = "the affenv developers"
copyright = "2026, the affenv developers"  # noqa: A001  (Sphinx's name)
release = version = __version__

extensions = [
    "myst_parser",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",
    "sphinx.ext.mathjax",
    "env_pages",  # docs/_ext/env_pages.py: one page per registered environment
]
source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
root_doc = "index"
# the lab notebooks kept beside the pages (mutation runs, one-off patches, raw run logs) are
# files the pages link to, not pages
exclude_patterns = ["_build", "one_step", "residual_runs", "**/runs"]

myst_enable_extensions = ["colon_fence", "dollarmath"]
myst_heading_anchors = 4  # links to a section (page.md#a-heading) are checked
# a study page's generated tables use heading levels of their own (#### under ##): a style
# warning, not a broken page or link, which stay errors
# warning, not a broken page or link, which stay errors; and a field name that two
# classes share (x of the observation and of the arm state) is an ambiguous target that
# nothing links to (nitpicky is off: a missing Python target is not reported either way)
suppress_warnings = ["myst.header", "ref.python"]

autosummary_generate = True
# autosummary writes a stub per module and never deletes one: the stubs of a moved or removed
# module would fail the build, so they are made anew at every build (the folder is ignored)
shutil.rmtree(Path(__file__).parent / "api" / "generated", ignore_errors=True)
autosummary_imported_members = False
# members defined in each module (a re-export, as affenv.ArmParameters, is documented once,
# where it is defined)
autodoc_default_options = {"members": True, "show-inheritance": True,
                           "ignore-module-all": True}
autodoc_inherit_docstrings = False  # gymnasium's and SB3's docstrings are theirs
autodoc_member_order = "bysource"
autodoc_typehints = "description"
napoleon_google_docstring = True
napoleon_numpy_docstring = False
napoleon_use_ivar = True  # a dataclass's Attributes section, not a second description


def _markdown_in_docstring(app, what, name, obj, options, lines):
    """The environments' docstrings are Markdown (their tables feed the generated pages):
    for autodoc, ``## Heading`` becomes a rubric and a pipe table a list-table."""
    out, i = [], 0
    while i < len(lines):
        line = lines[i]
        stripped = line.strip()
        if stripped.startswith("## "):
            out += [f".. rubric:: {stripped[3:]}", ""]
        elif stripped.startswith("|") and i + 1 < len(lines) and \
                set(lines[i + 1].strip()) <= set("|-: "):
            rows = []
            while i < len(lines) and lines[i].strip().startswith("|"):
                cells = [c.strip() for c in lines[i].strip().strip("|").split("|")]
                if not set("".join(cells)) <= set("-: "):
                    if not cells[0] and rows:  # a continuation row of the cell above
                        rows[-1] = [f"{a} {b}".strip()
                                    for a, b in zip(rows[-1], cells, strict=False)]
                    else:
                        rows.append(cells)
                i += 1
            out += ["", ".. list-table::", "   :header-rows: 1", ""]
            for row in rows:
                out += [f"   * - {row[0] or ' '}"] + [f"     - {c or ' '}" for c in row[1:]]
            out.append("")
            continue
        else:
            out.append(line)
        i += 1
    lines[:] = out


def setup(app):
    app.connect("autodoc-process-docstring", _markdown_in_docstring)

html_theme = "furo"
html_title = f"affenv {__version__}"
html_static_path: list[str] = []
