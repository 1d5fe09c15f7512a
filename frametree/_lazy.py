"""Module attributes imported on first use (PEP 562), for packages that keep heavy
dependencies off their import."""

from __future__ import annotations

from collections.abc import Callable, Iterable, Mapping
from importlib import import_module
from typing import Any

__all__ = ["lazy_getattr", "public_dir"]


def lazy_getattr(package: str, table: Mapping[str, str]) -> Callable[[str], Any]:
    """A module ``__getattr__`` that imports ``table[name]`` (relative to ``package``) on
    first use of ``name``, and keeps the value in the package's namespace."""
    def __getattr__(name: str) -> Any:
        if name in table:
            module = import_module(package)
            value = getattr(import_module(table[name], package), name)
            setattr(module, name, value)
            return value
        raise AttributeError(f"module {package!r} has no attribute {name!r}")

    return __getattr__


def public_dir(public: Iterable[str]) -> Callable[[], list[str]]:
    """A module ``__dir__`` listing its public names (``__all__``, loaded or not), so
    ``dir()`` and tab completion show the names imported on first use and hide the
    private modules and helpers behind them."""
    names = sorted(set(public))

    def __dir__() -> list[str]:
        return list(names)

    return __dir__
