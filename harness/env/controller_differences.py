"""Where a dataset's controller settings differ from robosuite's own default for its robot, key
by key. A file we did not write may carry a controller unlike the one its name suggests (another
gain, frame or limit, or a key mangled on the way) that no error shows; the cell's train.log
lists these lines, and a dataset card can show them. Reads robosuite's default config files
only: the same env_args always give the same lines."""

from __future__ import annotations

import json
from typing import Any

from harness.env.robosuite_import import import_robosuite

BODY_PARTS = "body_parts"


def default_controller(env_args: dict) -> dict | None:
    """robosuite's composite controller config for the env_args' first robot and controller
    type (BASIC where unsaid); None where robosuite has none for them."""
    kwargs = env_args.get("env_kwargs") or {}
    robots = kwargs.get("robots", "Panda")
    robot = robots if isinstance(robots, str) else next(iter(robots), "Panda")
    given = kwargs.get("controller_configs")
    kind = given.get("type", "BASIC") if isinstance(given, dict) else "BASIC"
    robosuite = import_robosuite()
    try:
        return robosuite.load_composite_controller_config(controller=kind, robot=str(robot))
    except Exception:  # noqa: BLE001 (an unknown controller or robot: any of several errors)
        return None


def controller_differences(env_args: dict) -> list[str]:
    """'controller_configs.body_parts.right.input_ref_frame: "world" (robosuite's default:
    "base")', one line per key that differs, is missing or is unknown to robosuite's default;
    [] where the env_args name no controller (robosuite builds its default) or the same one.
    A body part of the default that the file leaves out is not listed: robosuite drops the
    parts a robot does not have (a Panda has only `right`)."""
    given = (env_args.get("env_kwargs") or {}).get("controller_configs")
    if given is None:
        return []
    default = default_controller(env_args)
    if default is None:
        kind = given.get("type") if isinstance(given, dict) else given
        return [
            f"controller_configs: {_text(kind)} has no robosuite default for this robot "
            "to compare with"
        ]
    lines: list[str] = []
    _compare(given, default, "controller_configs", lines)
    return lines


def _compare(given: Any, default: Any, path: str, lines: list[str]) -> None:
    if not (isinstance(given, dict) and isinstance(default, dict)):
        if given != default:
            lines.append(f"{path}: {_text(given)} (robosuite's default: {_text(default)})")
        return
    for key, value in given.items():
        if key not in default:
            known = ", ".join(map(str, default))
            lines.append(
                f"{path}.{key}: {_text(value)}, a key robosuite's default does not have "
                f"(it has: {known})"
            )
        else:
            _compare(value, default[key], f"{path}.{key}", lines)
    if path.endswith(BODY_PARTS):
        return
    for key, value in default.items():
        if key not in given:
            lines.append(f"{path}.{key}: not set (robosuite's default: {_text(value)})")


def _text(value: Any) -> str:
    """A value as the file's JSON spells it, short enough for one line (a mapping by its size:
    its keys get lines of their own where they differ)."""
    if isinstance(value, dict):
        return f"{{{len(value)} keys}}"
    text = json.dumps(value)
    return text if len(text) <= 80 else text[:77] + "..."
