"""Every parameter of the autopilot, in the order it is served over MAVLink. Each one is declared once, in the
module that uses it; ``docs/parameters.md`` is generated from this list (``python scripts/gen_param_docs.py``), and
``tests/unit/autopilot/test_param_docs.py`` fails when the file is stale."""
from __future__ import annotations

from autopilot.commander import params as commander_params
from autopilot.commander.calibration import PARAMS as CAL_PARAMS
from autopilot.commander.failsafe_policy import FAILSAFE_PARAMS
from autopilot.commander.radio import PARAMS as RADIO_PARAMS
from autopilot.commander.service import PARAMS as SERVICE_PARAMS
from autopilot.commander.stick_override import PARAMS as OVERRIDE_PARAMS
from autopilot.control import params as control_params
from autopilot.control import registry
from autopilot.core.params import ParamDef
from autopilot.estimation.battery import PARAMS as BATTERY_PARAMS
from autopilot.estimation.params import PARAMS as ESTIMATOR_PARAMS
from autopilot.logger.ulog_topics import PARAMS as LOG_PARAMS
from autopilot.mavlink.identity import PARAMS as LINK_PARAMS
from autopilot.navigation import params as nav_params

GROUPS = (("Attitude controller selection", "autopilot/control/registry.py", registry.PARAMS),
          ("Flight-control gains", "autopilot/control/params.py", control_params.PARAMS),
          ("Commander: arming, landing, offboard loss", "autopilot/commander/params.py", commander_params.PARAMS),
          ("Navigation: auto modes, manual modes, RTL, orbit, follow-me", "autopilot/navigation/params.py",
           nav_params.PARAMS),
          ("Failsafes", "autopilot/commander/failsafe_policy.py", FAILSAFE_PARAMS),
          ("Stick override of the automatic modes", "autopilot/commander/stick_override.py", OVERRIDE_PARAMS),
          ("Radio: manual source, channel mapping, calibration, switches", "autopilot/commander/radio.py",
           RADIO_PARAMS),
          ("Estimator", "autopilot/estimation/params.py", ESTIMATOR_PARAMS),
          ("Battery estimator", "autopilot/estimation/battery.py", BATTERY_PARAMS),
          ("Sensor board mounting (level calibration)", "autopilot/commander/service.py", SERVICE_PARAMS),
          ("Sensor calibration", "autopilot/commander/calibration.py", CAL_PARAMS),
          ("MAVLink identity", "autopilot/mavlink/identity.py", LINK_PARAMS),
          ("Flight log", "autopilot/logger/ulog_topics.py", LOG_PARAMS))


def all_params() -> list[ParamDef]:
    return [d for _, _, defs in GROUPS for d in defs]


def _num(v: float) -> str:
    return f"{v:g}"


def markdown() -> str:
    """docs/parameters.md: one table per declaring module."""
    lines = ["# Parameters", "",
             "Generated from the parameter declarations by `python scripts/gen_param_docs.py`; do not edit by hand.",
             "Served over the MAVLink parameter protocol (REAL32, or INT32 sent bytewise as PX4 does), persisted in",
             "the parameters file, validated on every set (range, integer, stability rules). \"in flight: no\" means",
             "the value can only be changed while disarmed.", ""]
    for title, where, defs in GROUPS:
        lines += [f"## {title}", "", f"Declared in `{where}`.", "",
                  "| name | default | min | max | unit | type | in flight | description |",
                  "|---|---|---|---|---|---|---|---|"]
        for d in defs:
            lines.append(f"| `{d.name}` | {_num(d.default)} | {_num(d.min)} | {_num(d.max)} | {d.unit} | {d.type} | "
                         f"{'yes' if d.in_flight else 'no'} | {d.description.replace('|', '/')} |")
        lines.append("")
    return "\n".join(lines)

