"""Sphinx configuration of ROBI's documentation (``make docs``; strict: warnings are errors).

Sphinx with numpydoc because the docstrings are numpydoc (numpydoc is that format's own
renderer), sphinx-gallery because it runs ``examples/*.py`` at every build and shows the figures
they draw (as SciPy and matplotlib do), MyST so that the guide is Markdown like the README, and
the PyData theme, which ships its assets (no CDN: the site works offline).
"""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).parent
ROOT = HERE.parent
sys.path.insert(0, str(ROOT / "src"))
os.environ.setdefault("MPLBACKEND", "Agg")

from docutils.nodes import SkipNode as _SkipNode  # noqa: E402

from robi._version import __version__  # noqa: E402

project = "ROBI"
author = "the ROBI developers"
copyright = "2026, the ROBI developers"  # noqa: A001 - Sphinx's name
version = release = __version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.viewcode",
    "numpydoc",
    "myst_parser",
    "sphinx_gallery.gen_gallery",
]
source_suffix = {".rst": "restructuredtext", ".md": "markdown"}
exclude_patterns = ["_build", "sg_execution_times.rst", "auto_examples/sg_execution_times.rst",
                    "auto_examples/*.ipynb", "auto_examples/*.py",
                    "auto_examples/*.zip", "auto_examples/*.json", "auto_examples/*.md5"]
myst_heading_anchors = 3
myst_enable_extensions = ["colon_fence"]

autosummary_generate = True
# members where they are defined (a package's re-exports are documented once, at home)
autodoc_default_options = {"members": True, "show-inheritance": False,
                           "ignore-module-all": True}
autodoc_typehints = "none"  # the numpydoc sections carry the types and units
numpydoc_show_class_members = False
numpydoc_validation_checks: set[str] = set()

sphinx_gallery_conf = {
    "examples_dirs": str(ROOT / "examples"),
    "gallery_dirs": "auto_examples",
    "filename_pattern": r"/plot_",
    "download_all_examples": False,
    "remove_config_comments": True,
    "abort_on_example_error": True,
    "image_scrapers": ("matplotlib",),
    "write_computation_times": False,  # its page loads DataTables from a CDN
    "within_subsection_order": "FileNameSortKey",
}

html_theme = "pydata_sphinx_theme"
html_title = f"ROBI {__version__}"
html_theme_options = {"navigation_with_keys": False, "show_toc_level": 2,
                      "icon_links": [], "use_edit_page_button": False}
html_static_path: list[str] = []
# no MathJax (it would come from a CDN): formulas are written in Unicode, and any math node
# is shown as its source text by the "plain" renderer below
html_math_renderer = "plain"


def _absolute_values(app, what, name, obj, options, lines) -> None:
    """Let docstrings write |x| for an absolute value (reST would read a substitution)."""
    import re

    for k, line in enumerate(lines):
        if "|" in line and not re.match(r"\s*(\+|=|\| )", line):  # not tables, line blocks
            lines[k] = re.sub(r"(?<![\\|])\|([^|\n`]+?)\|(?!\|)", r"\\|\1\\|", line)


def _math_inline(self, node) -> None:
    self.body.append(f"<code class='math'>{self.encode(node.astext())}</code>")
    raise _SkipNode


def _math_block(self, node) -> None:
    self.body.append(f"<pre class='math'>{self.encode(node.astext())}</pre>")
    raise _SkipNode


def setup(app) -> None:
    """Connect the docstring hook and the offline math renderer."""
    app.connect("autodoc-process-docstring", _absolute_values)
    app.add_html_math_renderer("plain", (_math_inline, None), (_math_block, None))


def _cli_page() -> None:
    """Write the CLI reference from ``robi --help`` and each command's help (always current)."""
    import re

    robi = [sys.executable, "-m", "robi"]
    env = {**os.environ, "COLUMNS": "100", "NO_COLOR": "1", "TERM": "dumb"}
    top = subprocess.run([*robi, "--help"], capture_output=True, text=True, env=env,
                         check=True).stdout
    # click's plain help: "Commands:", then one "  name   summary" line each
    commands = re.findall(r"^  ([a-z][a-z-]+)(?: {2,}|$)", top.split("Commands:", 1)[1],
                          re.MULTILINE)
    parts = ["# The command line\n",
             "Every command prints its own help (`robi COMMAND --help`); bad input exits with "
             "status 2 and a one-paragraph message, never a traceback. This page is generated "
             "from that help at every build.\n", "```text", top.rstrip(), "```\n"]
    for name in commands:
        sub = [name] if name != "bicycle" else ["bicycle"]
        text = subprocess.run([*robi, *sub, "--help"], capture_output=True, text=True,
                              env=env, check=True).stdout
        parts += [f"## robi {name}\n", "```text", text.rstrip(), "```\n"]
    parts += ["## Environment\n",
              "- `ROBI_NO_FORK=1`: no forked helpers (the figure is drawn, and a study's runs "
              "computed, in the command's own process). Helpers are forked only where `fork` "
              "exists, the process has one thread and the machine more than one core.",
              "- `NUMBA_CACHE_DIR`: where the compiled code is kept (under `robi/` in it); "
              "without it `$XDG_CACHE_HOME/robi/numba`, else `~/.cache/robi/numba`. A fresh "
              "folder means compiling again: minutes, on a first run; `robi warm` does it "
              "ahead (`make run` and `make test` run it; `robi serve` compiles at its start, "
              "saying so on the page, and a run's time limit starts after it).",
              "- `OPENBLAS_NUM_THREADS`: the commands set it to 1 unless it is set (ROBI's "
              "matrices are small and its parallel work is whole runs in processes).",
              "- Dask: `sweep`, `rider-study` and `serve` can use a cluster; the other "
              "commands that compute mark it absent in their process (xarray imported it at "
              "its first Dataset, 0.7 s, only to ask whether the data were Dask arrays).\n"]
    (HERE / "guide" / "cli.md").write_text("\n".join(parts), encoding="utf-8")


_cli_page()
