"""Dask preload: makes the airprox checkout importable in a Dask scheduler or worker.

Start both from the checkout::

    dask scheduler --preload experiments/dask_preload.py
    dask worker tcp://HOST:8786 --nthreads 1 --preload experiments/dask_preload.py

The ``dask`` command's interpreter does not have the working directory on
``sys.path``, so without this the scheduler cannot deserialize airprox's tasks
and the worker cannot run them (``No module named 'experiments'``). Dask copies a
preload file into the worker's scratch directory before importing it, so the
checkout is found from the working directory, not from this file's location; an
explicit ``AIRPROX_CHECKOUT`` environment variable takes precedence.
"""

from __future__ import annotations

import os
import sys
from pathlib import Path


def checkout() -> Path:
    """The airprox checkout to import from.

    Raises
    ------
    ImportError
        Neither ``$AIRPROX_CHECKOUT`` nor the working directory holds one.
    """
    where = os.environ.get("AIRPROX_CHECKOUT") or os.getcwd()
    root = Path(where).resolve()
    if not (root / "experiments" / "jobs.py").is_file():
        raise ImportError(
            f"experiments/dask_preload.py: {root} is not an airprox checkout (no "
            "experiments/jobs.py); start the Dask scheduler and workers from the checkout "
            "or set AIRPROX_CHECKOUT=<checkout>"
        )
    return root


def add_checkout() -> Path:
    """Put the checkout first on ``sys.path`` (once) and in ``PYTHONPATH``, so the
    job processes a worker starts find it too; return it."""
    root = str(checkout())
    if root not in sys.path:
        sys.path.insert(0, root)
    paths = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    if root not in paths:
        os.environ["PYTHONPATH"] = os.pathsep.join([root, *paths])
    return Path(root)


add_checkout()
