"""Sphinx configuration: the user guide (MyST Markdown) and the API reference.

The reference is generated from the package: before reading the sources, one
page per public subpackage is written to ``api/`` listing its ``__all__``, and
autosummary writes a page per name. A name added to a subpackage's ``__all__``
appears without editing the docs.
"""

import importlib
import inspect
from pathlib import Path

import pdm2learn

project = "pdm2learn"
author = "The pdm2learn developers"
copyright = "2026, The pdm2learn developers"
release = pdm2learn.__version__
version = release

extensions = [
    "myst_parser",
    "numpydoc",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
]

source_suffix = {".md": "markdown", ".rst": "restructuredtext"}
exclude_patterns = ["_build"]
templates_path = ["_templates"]

myst_heading_anchors = 3

autosummary_generate = True
# The class template lists the methods (autodoc); numpydoc's own table of
# members would list them twice.
numpydoc_show_class_members = False

html_theme = "pydata_sphinx_theme"
html_title = f"pdm2learn {release}"
html_theme_options = {"navigation_depth": 2, "show_toc_level": 2}

# The subpackages whose __all__ is the public API, in reading order.
PUBLIC_MODULES = (
    "preprocessing",
    "tof",
    "rectification",
    "fusion",
    "pipeline",
    "classification",
    "calibration",
    "reconstruction",
    "hardware",
    "sources",
    "datasets",
    "simulation",
    "experiments",
    "workflow",
    "interop",
    "plugins",
    "exceptions",
    "acoustics",
    "utils",
)


def _section(title, names):
    if not names:
        return ""
    items = "".join(f"   {n}\n" for n in names)
    return (
        f"{title}\n{'-' * len(title)}\n\n"
        f".. autosummary::\n   :toctree: generated\n   :nosignatures:\n\n{items}\n"
    )


def module_page(name):
    """The reST page of ``pdm2learn.<name>``: its docstring, then its __all__."""
    module = importlib.import_module(f"pdm2learn.{name}")
    full = module.__name__
    members = {n: getattr(module, n) for n in module.__all__}
    classes = [n for n, v in members.items() if inspect.isclass(v)]
    functions = [n for n, v in members.items() if n not in classes and callable(v)]
    data = [n for n in members if n not in classes and n not in functions]
    return (
        f"{full}\n{'=' * len(full)}\n\n.. automodule:: {full}\n\n"
        + _section("Classes", classes)
        + _section("Functions", functions)
        + _data_section(full, {n: members[n] for n in data})
    )


def _data_section(module, data):
    """Constants by name and type: their docstrings would be their type's."""
    if not data:
        return ""
    entries = "".join(
        f".. py:data:: {name}\n   :module: {module}\n"
        f"   :type: {type(value).__name__}\n\n"
        for name, value in data.items()
    )
    return f"Data\n----\n\n{entries}"


def write_api_pages(app, config):
    folder = Path(app.srcdir) / "api"
    folder.mkdir(exist_ok=True)
    for name in PUBLIC_MODULES:
        page = folder / f"{name}.rst"
        text = module_page(name)
        # Unchanged pages are left alone, so Sphinx does not reread them.
        if not page.exists() or page.read_text(encoding="utf-8") != text:
            page.write_text(text, encoding="utf-8")


def skip_foreign_member(app, what, name, obj, skip, options):
    """Document a class's methods from pdm2learn, not those of its base classes
    from scikit-learn or sktime (documented there, in their own conventions)."""
    module = getattr(inspect.unwrap(obj), "__module__", None) or ""
    if what == "class" and not module.startswith("pdm2learn"):
        return True
    return None


def setup(app):
    app.connect("autodoc-skip-member", skip_foreign_member)
    # Before Sphinx lists the sources, so that autosummary sees the pages.
    app.connect("config-inited", write_api_pages)
