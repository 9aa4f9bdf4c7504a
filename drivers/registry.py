"""Registry that builds a driver from a config mapping (`{"type": "sim" | "motoros" | ...}`)."""

from __future__ import annotations

import dataclasses
import importlib
import json
from collections.abc import Callable, Mapping
from typing import Any, TypeVar

from drivers.errors import DriverConfigError

T = TypeVar("T")
Factory = Callable[[Mapping[str, Any]], T]  # factory(config) -> driver

# kind ("arm", "hand", "glove", "camera") -> type name -> factory(config) -> driver
_FACTORIES: dict[str, dict[str, Callable[[Mapping[str, Any]], Any]]] = {}
# The shipped drivers: kind -> type name -> the module whose `@register` defines it, imported
# only when that type is built (so a real-protocol driver loads without PyBullet).
BUILTIN_DRIVERS: dict[str, dict[str, str]] = {
    "arm": {"sim": "drivers.arm.sim_arm", "motoros": "drivers.arm.motoros_arm"},
    "hand": {"sim": "drivers.hand.sim_hand", "modbus": "drivers.hand.modbus_hand"},
    "glove": {
        "replay": "drivers.glove.sim_glove",
        "axis_studio": "drivers.glove.axis_studio_glove",
    },
    "camera": {
        "opencv": "drivers.camera.opencv_camera",
        "demo": "drivers.camera.demo_camera",
        "replay": "drivers.camera.replay_camera",
    },
}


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
    """Type names registered for a device kind, sorted (nothing is imported)."""
    return sorted(set(BUILTIN_DRIVERS.get(kind, {})) | set(_FACTORIES.get(kind, {})))


def parse_driver_spec(spec: str, kind: str = "device") -> dict[str, Any]:
    """A driver config from a setting or CLI value: a type name ("sim") or a JSON object with a
    "type" key ('{"type": "motoros", "host": "192.168.255.1"}')."""
    text = spec.strip()
    if not text.startswith("{"):
        if not text:
            raise DriverConfigError(f"{kind} driver spec is empty (a type name or a JSON object)")
        return {"type": text}
    try:
        config = json.loads(text)
    except json.JSONDecodeError as e:
        raise DriverConfigError(f"{kind} driver spec is not valid JSON: {e}") from e
    if not isinstance(config, dict):
        raise DriverConfigError(f"{kind} driver spec must be a JSON object")
    return config


def build_driver(kind: str, config: Mapping[str, Any]) -> Any:
    """Build the `kind` driver described by `config`; its `type` key picks the implementation."""
    if "type" not in config:
        raise DriverConfigError(
            f"{kind} driver config has no 'type' key (accepted: {registered_types(kind)})"
        )
    type_name = config["type"]
    module = BUILTIN_DRIVERS.get(kind, {}).get(type_name)
    if module is not None and type_name not in _FACTORIES.get(kind, {}):
        importlib.import_module(module)
    types = _FACTORIES.get(kind, {})
    if type_name not in types:
        raise DriverConfigError(
            f"unknown {kind} driver type {type_name!r} (accepted: {registered_types(kind)})"
        )
    params = {k: v for k, v in config.items() if k != "type"}
    return types[type_name](params)
