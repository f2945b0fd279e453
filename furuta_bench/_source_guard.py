"""One clear line when the uninstalled source tree is imported by accident.

The MJCF files live in the repository's top-level ``models/`` folder and are installed as
``furuta_bench.models`` (``pyproject.toml`` maps the folder). Python started from the
repository root puts the working directory first on ``sys.path``, so ``import furuta_bench``
finds ``./furuta_bench`` instead of the installed package, and that folder has no
``models``: the first model load would fail far from the cause. An editable install
(``pip install -e .``) maps ``furuta_bench.models`` onto ``models/`` even for the source tree,
so the check passes there.
"""

from __future__ import annotations

import importlib.util
import pathlib

__all__ = ["check_installed"]


def check_installed() -> None:
    """Raise ImportError (one line) unless ``furuta_bench.models`` is importable.

    Called from ``furuta_bench/__init__.py``: cheap (a spec lookup, nothing is imported).
    """
    package_dir = pathlib.Path(__file__).resolve().parent
    try:
        spec = importlib.util.find_spec("furuta_bench.models")
    except (ImportError, ValueError):
        spec = None
    if spec is None:
        raise ImportError(
            f"furuta_bench imported from the source tree at {package_dir} without installing it: "
            f"run pip install -e . or .venv/bin/python (Python started in the repository root imports ./furuta_bench "
            f"before an installed copy)"
        )
