"""Sphinx configuration of the gtc docs (make docs; offline, warnings are errors)."""

import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).parent / "_ext"))
os.environ.setdefault("MPLBACKEND", "Agg")

project = "gtc"
author = "the gtc authors"
try:
    import importlib.metadata

    release = importlib.metadata.version("gtc")
except importlib.metadata.PackageNotFoundError:  # not installed: autodoc fails anyway
    release = "unknown"
version = release

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.napoleon",
    "matplotlib.sphinxext.plot_directive",
    "gtc_docs",
]

# numpy-style and google-style docstrings; the package's plain docstrings render as text
napoleon_numpy_docstring = True
napoleon_google_docstring = False
# a class's Attributes section as fields, not as attributes autodoc documents a second time
napoleon_use_ivar = True
# a dataclass's Parameters say their units in words: no types taken from its annotations
# (they would be cross-references to names such as numpy.ndarray that no page documents)
napoleon_attr_annotations = False
autodoc_member_order = "bysource"
autodoc_typehints = "none"
autodoc_default_options = {"members": True, "undoc-members": True}
# every cross-reference must resolve (the paper-to-code map links into the API);
# a string annotation such as Union[bool, Vec] is no reference target
nitpicky = True
nitpick_ignore_regex = [("py:class", r"'?Union\[.*")]

# tutorial figures come from the tutorials' own code, run at build time
plot_include_source = True
plot_html_show_source_link = False
plot_html_show_formats = False
plot_formats = [("png", 80)]
# the tutorials' code runs in a folder that has the repository's examples/, as the tests do
plot_working_directory = str(Path(__file__).parent / "_build" / "plot_cwd")
Path(plot_working_directory).mkdir(parents=True, exist_ok=True)
if not (Path(plot_working_directory) / "examples").exists():
    (Path(plot_working_directory) / "examples").symlink_to(Path(__file__).resolve().parents[1] / "examples")
plot_rcparams = {"figure.figsize": (7.0, 3.2), "figure.dpi": 80}

exclude_patterns = ["_build"]
html_theme = "alabaster"
html_static_path = []
html_theme_options = {"description": "passivity-based tracking for torque-controlled arms", "fixed_sidebar": False}
# nothing is fetched at build or view time
html_use_opensearch = ""
