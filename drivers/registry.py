"""Registry that builds a driver from a config mapping (`{"type": "sim" | "motoros" | ...}`)."""

from __future__ import annotations

import dataclasses
from collections.abc import Callable, Mapping
from typing import Any, TypeVar

from drivers.errors import DriverConfigError

T = TypeVar("T")
Factory = Callable[[Mapping[str, Any]], T]  # factory(config) -> driver

# kind ("arm", "hand", "glove", "camera") -> type name -> factory(config) -> driver
_FACTORIES: dict[str, dict[str, Callable[[Mapping[str, Any]], Any]]] = {}


def register(kind: str, type_name: str) -> Callable[[Factory[T]], Factory[T]]:
    """Decorator registering `factory(config) -> driver` for a device kind and type name."""

    def decorator(factory: Factory[T]) -> Factory[T]:
        types = _FACTORIES.setdefault(kind, {})
        if type_name in types:
            raise DriverConfigError(f"{kind} driver type {type_name!r} is registered twice")
        types[type_name] = factory
        return factory

    return decorator


def reject_unknown_keys(config_class: type, config: Mapping[str, Any], what: str) -> None:
    """Raise DriverConfigError if `config` has keys that are not fields of the dataclass
    `config_class`; the message names them and the accepted ones."""
    accepted = sorted(f.name for f in dataclasses.fields(config_class))
    unknown = sorted(set(config) - set(accepted))
    if unknown:
        raise DriverConfigError(f"unknown {what} keys {unknown} (accepted: {accepted})")


def registered_types(kind: str) -> list[str]:
    """Type names registered for a device kind, sorted."""
    _import_builtin_drivers()
    return sorted(_FACTORIES.get(kind, {}))


def build_driver(kind: str, config: Mapping[str, Any]) -> Any:
    """Build the `kind` driver described by `config`; its `type` key picks the implementation."""
    _import_builtin_drivers()
    if "type" not in config:
        raise DriverConfigError(
            f"{kind} driver config has no 'type' key (accepted: {registered_types(kind)})"
        )
    types = _FACTORIES.get(kind, {})
    type_name = config["type"]
    if type_name not in types:
        raise DriverConfigError(
            f"unknown {kind} driver type {type_name!r} (accepted: {sorted(types)})"
        )
    params = {k: v for k, v in config.items() if k != "type"}
    return types[type_name](params)


def _import_builtin_drivers() -> None:
    """Import the driver packages so their `@register` decorators run."""
    import importlib

    for module in ("drivers.arm", "drivers.hand", "drivers.glove", "drivers.camera"):
        importlib.import_module(module)
