"""numba's ``njit``, typed as the function it compiles.

numba's decorators carry no annotations, so under mypy every compiled kernel would become
``Any`` and its callers would go unchecked. This is ``numba.njit`` itself at run time (same
options, same dispatcher, the same on-disk cache next to the kernel's module); to the type
checker the decorated kernel keeps its own signature.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

import numba

F = TypeVar("F", bound=Callable[..., Any])


def njit(**options: Any) -> Callable[[F], F]:
    """``numba.njit(**options)``: a decorator that returns the compiled dispatcher."""
    decorate: Callable[[F], F] = numba.njit(**options)  # numba.njit is unannotated (Any)
    return decorate
