"""Sphinx configuration of the fismc documentation.

Build: ``python -m sphinx -W -b html docs docs/_build/html`` (extra ``[docs]``). The API
reference (``api/``) is written here from every module's ``__all__``: each public object
on the page of the module that defines it, listed on its package's page too. The
notebooks of ``examples/`` are copied into ``gallery/`` and executed by myst-nb.
"""

import sys
from pathlib import Path

import fismc

HERE = Path(__file__).parent
sys.path.insert(0, str(HERE))
from apigen import copy_gallery, write_api, write_blocks_table  # noqa: E402

project = "fismc"
author = "the fismc developers"
copyright = "2026, the fismc developers"
release = fismc.__version__

extensions = [
    "sphinx.ext.autodoc",
    "sphinx.ext.mathjax",
    "numpydoc",
    "myst_nb",
]
myst_enable_extensions = ["dollarmath", "amsmath"]
myst_heading_anchors = 3
nb_execution_mode = "force"
nb_execution_timeout = 600
nb_execution_raise_on_error = True
numpydoc_show_class_members = False
numpydoc_class_members_toctree = False
autodoc_default_options = {"member-order": "bysource"}
autodoc_typehints = "none"
html_theme = "pydata_sphinx_theme"
html_title = "fismc"
html_theme_options = {"navigation_with_keys": False, "show_toc_level": 2}
html_static_path = []
exclude_patterns = ["_build", "what-it-is.md", "api/blocks-table.md"]
suppress_warnings = ["myst.header"]


write_api(HERE / "api")
write_blocks_table(HERE / "api" / "blocks-table.md")
copy_gallery(HERE / "gallery")
