"""The whole SITL in one process, without sockets or a clock (PX4 calls its version SIH): the simulator core and the
full autopilot vehicle (estimator, commander, failsafes, flight controller), joined through the real HIL byte
codecs of both sides, so every cycle crosses the same MAVLink contract as the two-process SITL.

Per 4 ms step, in the two-process order: the simulator frames HIL_SENSOR (and HIL_GPS, BATTERY_STATUS when due),
the autopilot decodes HIL_SENSOR and runs its cycle, answers HIL_ACTUATOR_CONTROLS, then reads the GPS and battery
messages stamped at this step; the simulator decodes the answer and advances the physics. The autopilot never
sees truth; ``core.truth()`` is there for tests and metrics.

Each message is exchanged as its field values through the message's payload layout (``mavwire.Spec.through``:
float32 rounding and integer widths, exactly what the receiver would decode), without framing, CRC and parsing,
which only cost time inside one process. ``wire=True`` exchanges real MAVLink frames instead; a test holds that
both give the same flight bit for bit (tests/integration/test_inprocess_exchange.py).
"""
# trirotor-native: compile  (the per-step path: compiled with mypyc, docs/performance.md)
from __future__ import annotations

import dataclasses
from typing import Mapping

from pymavlink.dialects.v20 import common as mavlink2

import mavwire
from autopilot.commander.script import FlightScript
from autopilot.control.model import by_name as model_by_name
from autopilot.core.cycle import StepResult, VehicleInputs
from autopilot.core.params import ParamStore
from autopilot.core.types import Event
from autopilot.mavlink.hil_codec import HIL_ACTUATOR_CONTROLS, HilDecoder, actuator_fields
from autopilot.mavlink.hil_codec import RECEIVED as AP_RECEIVED
from autopilot.vehicle import Vehicle
from autopilot.vehicle.parameters import all_params
from simulator.airframe import by_name as airframe_by_name
from simulator.airframe import with_errors
from simulator.core import SensorConfig, SimCore
from simulator.environment import Environment
from simulator.hil import RECEIVED as SIM_RECEIVED
from simulator.hil import (BATTERY_STATUS, HIL_GPS, HIL_SENSOR, RC_CHANNELS, SensorEncoder, battery_fields,
                           decode_actuators, gps_fields, rc_fields)
from simulator.rc import RcRadio

DRAG = 0.3  # [N s/m] the simulator process's default --drag
STEP_US = 4000  # [µs] one HIL_SENSOR period (250 Hz)
BATTERY_EVERY = 125  # steps between BATTERY_STATUS (2 Hz), as the simulator process sends it
RC_EVERY = 2  # steps between RC_CHANNELS (125 Hz), as the simulator process's radio sends them


class InProcessSitl:
    """One vehicle: ``step()`` advances 4 ms; ``events`` collects what the vehicle told people."""

    def __init__(self, seed: int = 0, airframe: str = "table1", env: Environment | None = None,
                 sensors: SensorConfig | None = None, params: Mapping[str, float] | None = None,
                 script: FlightScript | None = None, battery_soc: float = 1.0, drag: float = DRAG,
                 mass_scale: float = 1.0, inertia_scale: float = 1.0, wire: bool = False,
                 radio: RcRadio | None = None, sensor_errors: bool = False) -> None:
        """drag [N s/m]: the linear drag that couples the wind in (the simulator process's --drag default);
        mass_scale / inertia_scale: the plant's errors against the autopilot's model (simulator --mass-scale);
        wire: exchange framed MAVLink bytes instead of payload values (same flight, slower); radio: a simulated RC
        radio whose receiver sends RC_CHANNELS (simulator/rc.py), None for none; sensor_errors: an uncalibrated
        board (simulator/sensors/errors.py)."""
        af = with_errors(dataclasses.replace(airframe_by_name(airframe), drag_coeff=drag), mass_scale, inertia_scale)
        self.core = SimCore(af, env, seed=seed, sensors=sensors, sensor_errors=sensor_errors)
        self.core.set_battery_soc(battery_soc)
        self.model = model_by_name(airframe)
        store = ParamStore(all_params())
        for name, value in (params or {}).items():
            store.set(name, value)
        self.vehicle = Vehicle(self.model, store, script)
        self._sim_writer = mavwire.Writer(1, 200)
        self._ap_writer = mavwire.Writer(1, 1)
        self._encoder = SensorEncoder(self._sim_writer)
        self._ap_reader = mavwire.Reader(AP_RECEIVED)
        self._sim_reader = mavwire.Reader(SIM_RECEIVED)
        self._decoder = HilDecoder()
        self.wire = wire
        self.radio = radio
        self._frame = self.core.sample_sensors()
        self._cmd = (0.0, 0.0, 0.0, 0.0)
        self._k = 0
        self.events: list[Event] = []
        self.last: StepResult | None = None

    @property
    def time_us(self) -> int:
        return self.core.time_us

    def _to_autopilot(self, spec: mavwire.Spec, fields: tuple) -> list:
        """The messages the autopilot decodes from one simulator message (an empty list if a frame is refused)."""
        if self.wire:
            return self._ap_reader.parse(self._sim_writer.pack(spec, *fields)) or []
        return [self._ap_reader.specs[spec.id].through(fields, self._sim_writer.sysid, self._sim_writer.compid)]

    def _to_simulator(self, fields: tuple) -> list:
        """The messages the simulator decodes from the autopilot's HIL_ACTUATOR_CONTROLS."""
        if self.wire:
            return self._sim_reader.parse(self._ap_writer.pack(HIL_ACTUATOR_CONTROLS, *fields)) or []
        spec = self._sim_reader.specs[HIL_ACTUATOR_CONTROLS.id]
        return [spec.through(fields, self._ap_writer.sysid, self._ap_writer.compid)]

    def step(self) -> StepResult | None:
        """One exchange and 4 ms of physics; the vehicle's StepResult (None if HIL_SENSOR was not decoded)."""
        core, frame = self.core, self._frame
        sensor = self._to_autopilot(HIL_SENSOR, self._encoder.fields(frame))
        gps = gps_fields(frame)
        extra = [] if gps is None else self._to_autopilot(HIL_GPS, gps)
        if self._k % BATTERY_EVERY == 0 and core.battery_connected:
            extra += self._to_autopilot(BATTERY_STATUS, battery_fields(core.battery))
        if self.radio is not None and self._k % RC_EVERY == 0:
            pulses = self.radio.frame(core.time_us)
            if pulses is not None:
                extra += self._to_autopilot(RC_CHANNELS, rc_fields(pulses, core.time_us))
        result = None
        for m in sensor:
            status, imu, mag, baro = self._decoder.sensor(m)
            if status in ("ok", "reset") and imu is not None:
                v = self.vehicle
                dt_s = (imu.time_us - v.time_us) * 1e-6 if v.time_us >= 0 else STEP_US * 1e-6
                result = v.step(VehicleInputs(imu, mag, baro, dt_s, None))
                self.events.extend(result.events)
                for a in self._to_simulator(actuator_fields(result.actuators, True, self.model)):
                    if a.get_msgId() == mavlink2.MAVLINK_MSG_ID_HIL_ACTUATOR_CONTROLS:
                        _, self._cmd = decode_actuators(a, core.airframe)
        for m in extra:
            mid = m.get_msgId()
            if mid == mavlink2.MAVLINK_MSG_ID_HIL_GPS:
                s = self._decoder.gps(m, max(self.vehicle.time_us, 0))
                if s is not None:
                    self.events.extend(self.vehicle.on_gps(s))
            elif mid == mavlink2.MAVLINK_MSG_ID_BATTERY_STATUS:
                b = self._decoder.battery(m, max(self.vehicle.time_us, 0))
                if b is not None:
                    self.vehicle.on_battery(b)
            elif mid == mavlink2.MAVLINK_MSG_ID_RC_CHANNELS:
                f = self._decoder.rc(m, max(self.vehicle.time_us, 0))
                if f is not None:
                    self.vehicle.rc_input(f)
        self._frame = core.step(self._cmd, STEP_US)
        self._k += 1
        self.last = result
        return result

    def run(self, seconds: float) -> None:
        """Advance ``seconds`` of simulated time."""
        for _ in range(round(seconds * 1e6 / STEP_US)):
            self.step()

    def run_until(self, predicate, timeout_s: float) -> bool:
        """Step until ``predicate(self)`` holds (True) or timeout_s of simulated time passed (False)."""
        for _ in range(round(timeout_s * 1e6 / STEP_US)):
            self.step()
            if predicate(self):
                return True
        return False
