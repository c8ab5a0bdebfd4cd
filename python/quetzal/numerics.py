"""A fit's floating-point trouble said in one line: numpy's warnings silenced while it runs, its
results checked for non-finite values afterwards.

A leaf module: the standard library and :mod:`quetzal.errors` at the top, numpy inside the
functions, so the command line imports it without paying for numpy.
"""

from __future__ import annotations

import contextlib
import warnings

from quetzal.errors import UsageError

__all__ = ["quiet_numerics", "require_finite"]


@contextlib.contextmanager
def quiet_numerics():
    """numpy's floating-point warnings (overflow, invalid, divide) and RuntimeWarnings silenced for
    a fit: they would reach the user as lines of noise. The caller checks the results with
    :func:`require_finite` instead, which says what failed in one line."""
    import numpy as np

    with np.errstate(all="ignore"), warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)
        yield


def require_finite(fields: dict, what: str, prog: str = "quetzal") -> None:
    """Each value of ``fields`` ({name: number or array}, None skipped) must be finite; a UsageError
    naming the first that is not, e.g. "the fit gave kF = nan for motor 1"."""
    import numpy as np

    for name, value in fields.items():
        if value is None:
            continue
        arr = np.asarray(value, dtype=float)
        if not np.all(np.isfinite(arr)):
            shown = f"{float(arr):g}" if arr.ndim == 0 else "a non-finite value"
            raise UsageError(f"{what}: {name} is {shown}; the data do not determine it (check the input's values)",
                             prog)
