"""arm_jaco: the arm driver. Executes exactly-accepted trajectories on a simulated or a real JACO 2,
publishes arm/state at the control rate, and stops on arm/stop, force over the limit or heartbeat silence."""

from __future__ import annotations

import time
from dataclasses import dataclass

from common.comb import FORCE_HARD_CAP_N
from common.config import Config
from common.jaco.safety_settings import SafetySettings
from common.runtime import ServiceContext
from common.wire import spec
from services.arm_jaco.arm_driver import (
    CONTROL_RATE_HZ,
    ArmDriver,
    DriverSettings,
)
from services.arm_jaco.backend import ArmBackend
from services.arm_jaco.force_yield import YieldSettings
from services.arm_jaco.give_way import GiveWaySettings


@dataclass(kw_only=True)
class Settings:
    """[arm_jaco]: which arm, and the driver's own limits (the head and workspace are in [safety])."""

    backend: str = spec("sim", choices=("sim", "jaco"), doc="sim: the simulated arm in the world of [sim]; jaco: a JACO 2 over USB")
    force_limit_n: float = spec(5.0, lo=0.5, hi=FORCE_HARD_CAP_N, doc="above this force the comb gives way out of the hair and the arm stops, until the user sets theirs (ui/settings); 15 N at most")
    heartbeat_timeout_s: float = spec(0.5, lo=0.1, hi=0.5, doc="stop when whoever accepted the stroke is silent this long")
    max_preview_age_s: float = spec(60.0, lo=1, hi=600, doc="an accept for an older preview is refused")
    give_way_m: float = spec(0.05, lo=0.005, hi=0.15, doc="after a force trip the comb gives way out of the hair at least this far")
    give_way_max_m: float = spec(0.15, lo=0.005, hi=0.3, doc="and at most this far, following a head that keeps pressing")
    give_way_speed_m_s: float = spec(0.05, lo=0.01, hi=0.1, doc="the comb's speed out of the hair as it gives way")
    force_yield: bool = spec(False, doc="experimental: above half the force limit the comb gives way out of the hair (force_yield.py); off by default: in sway_study it cut the p90 force but worsened the worst stop")
    force_yield_max_m: float = spec(0.02, lo=0.001, hi=0.03, doc="how far the comb may give way")
    jaco_sdk_path: str = spec("", doc="jaco: path of Kinova.API.USBCommandLayerUbuntu.so (Kinova SDK 5.x)")
    jaco_serial: str = spec("", max_len=20, doc="jaco: serial number of the arm to use; empty: the first one found")
    jaco_position_gain: float = spec(2.0, lo=0.0, hi=10.0, doc="jaco: velocity correction per rad of tracking error, 1/s")


def open_backend(s: Settings, config: Config) -> ArmBackend:
    """The chosen backend; each one's module (and the hardware SDK) is imported only when chosen."""
    dt = 1.0 / CONTROL_RATE_HZ
    if s.backend == "sim":
        from services.arm_jaco.sim_arm import open_sim_arm

        return open_sim_arm(config, dt)
    from services.arm_jaco.jaco_arm import JacoArm

    return JacoArm(s.jaco_sdk_path, serial=s.jaco_serial, position_gain=s.jaco_position_gain, dt=dt)


def run(ctx: ServiceContext) -> None:
    s: Settings = ctx.settings
    driver_settings = DriverSettings(
        safety=ctx.config.section("safety", SafetySettings), force_limit_n=s.force_limit_n,
        heartbeat_timeout_s=s.heartbeat_timeout_s, max_preview_age_s=s.max_preview_age_s,
        give_way=GiveWaySettings(distance_m=s.give_way_m, max_distance_m=max(s.give_way_m, s.give_way_max_m),
                                 speed_m_s=s.give_way_speed_m_s),
        force_yield=YieldSettings(enabled=s.force_yield, max_offset_m=s.force_yield_max_m))
    inbox = ctx.bus.inbox("arm/stop", "arm/trajectory", "arm/decision", "ui/heartbeat", "ui/settings", "head/estimate")
    state_out, events_out = ctx.bus.publisher("arm/state"), ctx.bus.publisher("arm/event")
    strokes_out = ctx.bus.publisher("sim/stroke")
    with open_backend(s, ctx.config) as backend:
        driver = ArmDriver(backend, driver_settings, ctx.log)
        period, start, n = 1.0 / CONTROL_RATE_HZ, time.monotonic(), 0
        while ctx.running():
            now = time.monotonic()
            for m in inbox.drain("ui/settings"):
                driver.user_settings(m)
            for m in inbox.drain("head/estimate"):
                driver.head(m, now)
            for m in inbox.drain("arm/trajectory"):
                driver.preview(m, now)
            for m in inbox.drain("ui/heartbeat"):
                driver.heartbeat(m, now)
            for m in inbox.drain("arm/decision"):
                driver.decide(m, now)
            # Stops last: a stop that arrives with an accept in the same cycle wins.
            for m in inbox.drain("arm/stop"):
                driver.stop(m)
            cycle = driver.step(now)
            state_out.put(cycle.state)
            for event in cycle.events:
                events_out.put(event)
            if cycle.stroke is not None:
                strokes_out.put(cycle.stroke)
            # Deadline scheduling: a late cycle is followed by a shorter wait, never by a burst.
            n += 1
            next_due = start + n * period
            if not ctx.sleep(max(0.0, next_due - time.monotonic())):
                break
            if time.monotonic() - next_due > period:
                start, n = time.monotonic(), 0
