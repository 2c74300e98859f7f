"""Which services are up (from their liveliness tokens) and what the page must disable without them.

Plain words throughout: the page shows `blocked[control]` next to the control it disables, so a
person knows which part is missing rather than seeing a grey button. STOP depends on nothing here:
it is never disabled (with the arm driver down there is no motion to stop, and the page says so).
"""

from __future__ import annotations

from dataclasses import dataclass

SERVICE_ROLES: dict[str, str] = {
    "camera_kinect": "the camera",
    "segmenter": "hair finding",
    "planner": "path planning",
    "trajectory": "the arm's motion preview",
    "arm_jaco": "the arm driver",
    "ui_bridge": "this page's server",
}

# control -> the services it needs, in the order the reason names them
NEEDS: dict[str, tuple[str, ...]] = {
    "pick": ("camera_kinect", "segmenter", "planner", "trajectory"),
    "accept": ("trajectory", "arm_jaco"),
}
CONTROL_WORDS = {"pick": "Picking a start point", "accept": "Accept"}


@dataclass(frozen=True)
class Health:
    services: list[dict[str, object]]  # [{"name", "role", "up"}] in SERVICE_ROLES order
    blocked: dict[str, str]  # control -> why it is disabled ("" when it is not)
    stop_note: str  # what STOP can do right now


def health(alive: set[str]) -> Health:
    """The page's view of `alive`, the set of services whose liveliness token is present."""
    services = [{"name": n, "role": r, "up": n in alive} for n, r in SERVICE_ROLES.items()]
    blocked = {}
    for control, needs in NEEDS.items():
        down = [n for n in needs if n not in alive]
        blocked[control] = "" if not down else (
            f"{CONTROL_WORDS[control]} is off: {_and(f'{SERVICE_ROLES[n]} ({n})' for n in down)} "
            f"{'is' if len(down) == 1 else 'are'} not running.")
    stop_note = "" if "arm_jaco" in alive else "The arm driver (arm_jaco) is not running, so the arm cannot move."
    return Health(services, blocked, stop_note)


def _and(items) -> str:
    items = list(items)
    return items[0] if len(items) == 1 else ", ".join(items[:-1]) + " and " + items[-1]
