"""Sphinx configuration of the cac-design documentation.

Build: ``python -m sphinx -W --keep-going -n -b html docs docs/_build/html`` (the ``docs`` extra installs what it
needs).  The tutorials are MyST notebooks executed at build time (myst-nb, cached in ``docs/_build/.jupyter_cache``);
the CLI reference is generated from the argument parsers (sphinx-argparse), the API from the numpydoc docstrings,
the limits and the scenario fields from the code that holds them (``_ext/cacdocs.py``).
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
sys.path.insert(0, str(HERE / "_ext"))
sys.path.insert(0, str(ROOT))  # this tree's cac_design, before any installed copy
# the notebooks' kernels import this tree's package too, and run their commands in a scratch directory
os.environ["PYTHONPATH"] = os.pathsep.join([str(ROOT)] + [p for p in [os.environ.get("PYTHONPATH", "")] if p])

import cac_design  # noqa: E402

project = "cac-design"
author = "cac-design developers"
copyright = "the cac-design developers; BSD-3-Clause"
release = version = cac_design.__version__

extensions = [
    "myst_nb",
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "numpydoc",
    "sphinx.ext.mathjax",
    "sphinxarg.ext",
    "cacdocs",
]
source_suffix = {".md": "myst-nb", ".rst": "restructuredtext"}
exclude_patterns = ["_build", "_generated/*", "Thumbs.db", ".DS_Store", "**/.ipynb_checkpoints"]
html_theme = "furo"
html_title = f"cac-design {release}"

# MyST: dollar math, definition lists, fenced directives; links between pages are checked (-n)
myst_enable_extensions = ["dollarmath", "amsmath", "colon_fence", "deflist"]
myst_heading_anchors = 4

# notebooks: executed at build time, cached by content (a rebuild with unchanged tutorials runs nothing);
# a cell that raises fails the build
nb_execution_mode = os.environ.get("CAC_DOCS_EXECUTE", "cache")
nb_execution_cache_path = str(HERE / "_build" / ".jupyter_cache")
nb_execution_timeout = 300
nb_execution_raise_on_error = True
nb_execution_show_tb = True
nb_merge_streams = True

# API from the numpydoc docstrings
autodoc_default_options = {"members": False}
autodoc_typehints = "none"
numpydoc_show_class_members = False
numpydoc_xref_param_type = False
numpydoc_validation_checks: set[str] = set()

# -n (nitpicky) checks every cross-reference inside the project; names of other projects (numpy, casadi, the
# standard library) have no inventory here (the build needs no network), so they are not checked
nitpick_ignore_regex = [(r"py:.*", r"(?!cac_design\b).*")]
# internal names the docstrings refer to that the reference does not (yet) document on a page of their own; any
# other broken reference inside the project fails the build
nitpick_ignore = [
    ("py:" + kind, name)
    for kind, names in {
        "class": [
            "cac_design.analysis.certificate.Certificate",
            "cac_design.codegen.ModelFunctions",
            "cac_design.spec.spatial.SpatialRobotSpec",
            "cac_design.executors.DaskExecutor",
            "cac_design.executors.SerialExecutor",
            "cac_design.study.search.SearchSettings",
            "cac_design.study.spec.BatchSpec",
            "cac_design.study.spec.ParameterVariation",
            "cac_design.symbolic.certify.Bound",
            "cac_design.symbolic.spatial_model.SpatialModel",
            "cac_design.spec.delays.RecordedDelay",
            "cac_design.spec.delays.SinusoidDelay",
        ],
        "func": [
            "cac_design.analysis.closed_form.delay_margin_closed_form",
            "cac_design.codegen.build_model",
            "cac_design.codegen.certify_bounds",
            "cac_design.analysis.margin.delay_margin",
            "cac_design.sim.measure.measure",
            "cac_design.study.profiles.default_bounds",
            "cac_design.study.profiles.random_smooth_delay",
            "cac_design.study.profiles.resample_trace",
        ],
        "meth": [
            "cac_design.analysis.resolve.ResolvedLmiInputs.provenance",
            "cac_design.spec.delays.DelayBounds.as_dict",
        ],
        "mod": ["cac_design.analysis.closed_form", "cac_design.spec.urdf"],
        "obj": ["cac_design.analysis.resolve.lmi_inputs_for"],
        "data": ["cac_design.reporting.style.PAGE_WIDTH", "cac_design.analysis.lmi_inputs.PAPER_RHO_MAX"],
    }.items()
    for name in names
]

# |dT/dt| and the like in help texts and docstrings are absolute values, not reST substitutions
rst_prolog = "\n".join(
    f".. |{s}| replace:: \\|{s}\\|" for s in ("dT/dt", "dT_m/dt", "dT_s/dt", "Ṫ_i", "Ṫ", "t*", "value")
)
