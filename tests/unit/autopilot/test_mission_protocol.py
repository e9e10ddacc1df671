"""The mission protocol, vehicle side, against a simulated ground station (GIVEN / WHEN / THEN).

Every message crosses a real MAVLink 2 encode/decode (pymavlink's development dialect) in both directions, so
float32 rounding and the wire layouts are those of a real link. Every bad input must give its MAV_MISSION_RESULT
and leave the committed plan as it was."""
from __future__ import annotations

import math
import struct

import pytest
from pymavlink.dialects.v20 import development as m

from autopilot.core.topics import MissionItem, Plan
from autopilot.mavlink.mission_protocol import RETRY_S, TIMEOUT_S, MissionProtocol, Outgoing
from autopilot.navigation import plan as pl
from tests.unit.autopilot.test_plan import LAT, LON, item, mavsdk_geofence, mavsdk_mission, mavsdk_rally, numbered

NAN = math.nan
VEHICLE = (1, 1)


class FakeVehicle:
    """The vehicle's side of the callbacks: plans by type (validated on commit, as the vehicle's PlanBook does), an
    optional refusal, the set-current calls."""

    def __init__(self) -> None:
        self.plans = {t: Plan(t) for t in (0, 1, 2)}
        self.refusal = ""
        self.commits: list[Plan] = []
        self.current: list[int] = []

    def get_plan(self, t: int) -> Plan:
        return self.plans[t]

    def commit(self, plan: Plan) -> tuple[int, str]:
        code, why = pl.validate_plan(plan)
        if code != pl.ACCEPTED:
            return code, why
        if self.refusal:
            return pl.ERROR, self.refusal
        self.plans[plan.mission_type] = plan
        self.commits.append(plan)
        return pl.ACCEPTED, ""

    def set_current(self, seq: int) -> str:
        self.current.append(seq)
        return "" if not self.refusal else self.refusal


class Gcs:
    """A ground station on one link: builds messages, sends them over the wire and reads the answers."""

    def __init__(self, proto: MissionProtocol, sysid: int = 245, compid: int = 190, link: int = 0) -> None:
        self.proto, self.link = proto, link
        self.tx = m.MAVLink(None, srcSystem=sysid, srcComponent=compid)
        self.rx = m.MAVLink(None, srcSystem=VEHICLE[0], srcComponent=VEHICLE[1])
        self.decoder = m.MAVLink(None)
        self.decoder.robust_parsing = True
        self.now = 0.0

    def wire(self, msg, mav):
        out = self.decoder.parse_buffer(msg.pack(mav))
        assert out and len(out) == 1 and out[0].get_type() != "BAD_DATA"
        return out[0]

    def replies(self, outs: list[Outgoing]) -> list:
        assert all(o.link == self.link for o in outs), "a reply left on another link"
        return [self.wire(o.msg, self.rx) for o in outs]

    def send(self, msg, dt: float = 0.01) -> list:
        self.now += dt
        return self.replies(self.proto.handle(self.wire(msg, self.tx), self.link, self.now))

    def tick(self, now: float) -> list:
        self.now = now
        return self.replies(self.proto.tick(now))

    # message builders, addressed to the vehicle
    def count(self, n: int, t: int = 0):
        return m.MAVLink_mission_count_message(*VEHICLE, n, t)

    def item(self, it: MissionItem, is_int: bool = True):
        if is_int:
            return m.MAVLink_mission_item_int_message(*VEHICLE, it.seq, it.frame, it.command, it.current,
                                                      it.autocontinue, it.param1, it.param2, it.param3, it.param4,
                                                      it.x, it.y, it.z, it.mission_type)
        scale = 1e-7 if it.frame in pl.GLOBAL_FRAMES else 1.0
        x = NAN if it.x == pl.UNSET_INT else it.x * scale
        y = NAN if it.y == pl.UNSET_INT else it.y * scale
        return m.MAVLink_mission_item_message(*VEHICLE, it.seq, it.frame, it.command, it.current, it.autocontinue,
                                              it.param1, it.param2, it.param3, it.param4, x, y, it.z,
                                              it.mission_type)

    def ack(self, code: int, t: int = 0):
        return m.MAVLink_mission_ack_message(*VEHICLE, code, t)

    def upload(self, items: list[MissionItem], t: int | None = None, is_int: bool = True) -> list:
        """The whole upload as a GCS does it: COUNT, then each requested item; the vehicle's last answer."""
        t = items[0].mission_type if t is None and items else (t or 0)
        out = self.send(self.count(len(items), t))
        for _ in range(2 * len(items) + 2):
            if len(out) != 1 or out[0].get_type() not in ("MISSION_REQUEST_INT", "MISSION_REQUEST"):
                return out
            out = self.send(self.item(items[out[0].seq], is_int))
        return out

    def download(self, t: int = 0, is_int: bool = True) -> list:
        """The whole download: REQUEST_LIST, each item in turn, the final ACK; the items received."""
        (count,) = self.send(m.MAVLink_mission_request_list_message(*VEHICLE, t))
        assert count.get_type() == "MISSION_COUNT" and count.mission_type == t
        cls = m.MAVLink_mission_request_int_message if is_int else m.MAVLink_mission_request_message
        got = []
        for seq in range(count.count):
            (msg,) = self.send(cls(*VEHICLE, seq, t))
            assert msg.get_type() == ("MISSION_ITEM_INT" if is_int else "MISSION_ITEM") and msg.seq == seq
            got.append(msg)
        assert self.send(self.ack(pl.ACCEPTED, t)) == []
        return got


def f32(v: float) -> int:
    return struct.unpack("<I", struct.pack("<f", v))[0]


def bits(msg) -> tuple:
    """Every field of an item message, floats as their float32 bit patterns."""
    return tuple(f32(getattr(msg, k)) if isinstance(getattr(msg, k), float) else getattr(msg, k)
                 for k in msg.fieldnames if k not in ("target_system", "target_component"))


def same(a, b) -> bool:
    """Two item sequences are equal field for field (NaN included, as float32 bits)."""
    def key(it: MissionItem) -> tuple:
        return tuple(f32(v) if isinstance(v, float) else v for v in it)
    return [key(it) for it in a] == [key(it) for it in b]


def only(out: list, kind: str):
    assert len(out) == 1 and out[0].get_type() == kind, [o.get_type() for o in out]
    return out[0]


def acked(out: list, code: int, t: int | None = None):
    a = only(out, "MISSION_ACK")
    assert a.type == code, a.type
    assert t is None or a.mission_type == t
    return a


@pytest.fixture
def vehicle() -> FakeVehicle:
    return FakeVehicle()


@pytest.fixture
def proto(vehicle) -> MissionProtocol:
    return MissionProtocol(*VEHICLE, vehicle.get_plan, vehicle.commit, vehicle.set_current)


@pytest.fixture
def gcs(proto) -> Gcs:
    return Gcs(proto)


def loaded(vehicle: FakeVehicle, gcs: Gcs) -> Plan:
    """GIVEN a vehicle with the MAVSDK mission committed."""
    acked(gcs.upload(mavsdk_mission()), pl.ACCEPTED, 0)
    return vehicle.plans[0]


# ------------------------------------------------------------------------------------------------- round trips
@pytest.mark.parametrize("items", [mavsdk_mission(), mavsdk_geofence(), mavsdk_rally()],
                         ids=["mission", "geofence", "rally"])
def test_int_upload_then_download_is_bit_identical(vehicle, proto, gcs, items):
    # GIVEN the items MAVSDK sends WHEN uploaded in int mode
    t = items[0].mission_type
    sent = [gcs.wire(gcs.item(it), gcs.tx) for it in items]
    a = acked(gcs.upload(items), pl.ACCEPTED, t)
    # THEN the vehicle committed exactly them, with their CRC as the plan id
    plan = vehicle.plans[t]
    assert [bits(gcs.item(i)) for i in plan.items] == [bits(s) for s in sent]
    assert plan.opaque_id == pl.plan_crc(plan.items) != 0
    if "opaque_id" in a.fieldnames:
        assert a.opaque_id == plan.opaque_id
    assert proto.state == "idle" and proto.events == []
    # WHEN downloaded THEN every field comes back bit for bit
    got = gcs.download(t)
    assert [bits(g) for g in got] == [bits(s) for s in sent]
    assert proto.state == "idle"


@pytest.mark.parametrize("items", [mavsdk_mission(), mavsdk_geofence(), mavsdk_rally()],
                         ids=["mission", "geofence", "rally"])
def test_float_upload_then_download_returns_the_same_float32_values(vehicle, proto, gcs, items):
    # GIVEN a ground station that answers the first MISSION_REQUEST_INT with a MISSION_ITEM (float)
    t = items[0].mission_type
    first = gcs.send(gcs.count(len(items), t))
    assert only(first, "MISSION_REQUEST_INT").seq == 0
    out = gcs.send(gcs.item(items[0], is_int=False))
    # THEN the vehicle switches to float requests, as PX4 does
    assert only(out, "MISSION_REQUEST").seq == 1
    for it in items[1:]:
        out = gcs.send(gcs.item(it, is_int=False))
    acked(out, pl.ACCEPTED, t)
    # AND a float download returns the float32 values that were sent (degE7 holds a float32 degree exactly)
    sent = [gcs.wire(gcs.item(it, is_int=False), gcs.tx) for it in items]
    got = gcs.download(t, is_int=False)
    assert [bits(g) for g in got] == [bits(s) for s in sent]
    # AND an int download returns those float32 degrees as degE7 (float32 keeps ~0.4 m at 47°)
    e7 = [(round(s.x * 1e7), round(s.y * 1e7)) if s.frame in pl.GLOBAL_FRAMES else (s.x, s.y) for s in sent]
    assert [(g.x, g.y) for g in gcs.download(t)] == e7


def test_a_float_upload_with_nan_coordinates_round_trips_as_nan(vehicle, gcs):
    # GIVEN a takeoff "here" sent as MISSION_ITEM with NaN latitude and longitude
    here = item(22, 3, (NAN,) * 4, pl.UNSET_INT, pl.UNSET_INT, 5.0, current=1)
    gcs.send(gcs.count(1))
    acked(gcs.send(gcs.item(here, is_int=False)), pl.ACCEPTED)
    assert vehicle.plans[0].items[0].x == pl.UNSET_INT
    (msg,) = gcs.download(0, is_int=False)
    assert math.isnan(msg.x) and math.isnan(msg.y)
    (msg,) = gcs.download(0)
    assert (msg.x, msg.y) == (pl.UNSET_INT, pl.UNSET_INT)


def test_mavsdk_refusing_float_requests_switches_the_vehicle_back_to_int(vehicle, gcs):
    # GIVEN a vehicle in float mode with this ground station (it used MISSION_ITEM before)
    gcs.send(gcs.count(1))
    acked(gcs.send(gcs.item(mavsdk_mission()[1]._replace(seq=0), False)), pl.ACCEPTED)
    # WHEN an upload starts, the vehicle asks with MISSION_REQUEST, and MAVSDK answers UNSUPPORTED
    assert only(gcs.send(gcs.count(2)), "MISSION_REQUEST").seq == 0
    out = gcs.send(gcs.ack(pl.UNSUPPORTED))
    # THEN the vehicle asks again in int mode and the upload completes
    assert only(out, "MISSION_REQUEST_INT").seq == 0
    items = mavsdk_mission()[:2]
    gcs.send(gcs.item(items[0]))
    acked(gcs.send(gcs.item(items[1])), pl.ACCEPTED)
    assert same(vehicle.plans[0].items, items)


def test_an_identical_upload_is_accepted_without_a_new_commit(vehicle, gcs):
    # GIVEN a committed mission WHEN the same one is uploaded again THEN ACCEPTED, and nothing reset (PX4: same CRC)
    loaded(vehicle, gcs)
    acked(gcs.upload(mavsdk_mission()), pl.ACCEPTED, 0)
    assert len(vehicle.commits) == 1


# ------------------------------------------------------------------------------------------------- bad uploads
def test_a_gap_in_the_sequence_is_dropped_and_re_requested(vehicle, gcs):
    items = mavsdk_mission()
    gcs.send(gcs.count(len(items)))
    assert only(gcs.send(gcs.item(items[0])), "MISSION_REQUEST_INT").seq == 1
    # WHEN item 2 arrives instead of item 1 THEN it is dropped silently
    assert gcs.send(gcs.item(items[2])) == []
    # AND the retry asks for item 1 again
    assert only(gcs.tick(gcs.now + RETRY_S), "MISSION_REQUEST_INT").seq == 1
    out = gcs.send(gcs.item(items[1]))
    for it in items[2:]:
        assert only(out, "MISSION_REQUEST_INT").seq == it.seq
        out = gcs.send(gcs.item(it))
    acked(out, pl.ACCEPTED)
    assert same(vehicle.plans[0].items, items)


@pytest.mark.parametrize("stray", [0, 3, 1000])
def test_duplicate_or_out_of_order_items_are_dropped(vehicle, gcs, stray):
    items = mavsdk_mission()
    gcs.send(gcs.count(len(items)))
    gcs.send(gcs.item(items[0]))
    gcs.send(gcs.item(items[1]))
    # WHEN a duplicate (0) or an item from the future arrives THEN no answer and no state change
    assert gcs.send(gcs.item(items[0]._replace(seq=stray))) == []
    out = gcs.send(gcs.item(items[2]))
    assert only(out, "MISSION_REQUEST_INT").seq == 3
    for it in items[3:]:
        out = gcs.send(gcs.item(it))
    acked(out, pl.ACCEPTED)
    assert same(vehicle.plans[0].items, items)


BAD_ITEMS = [
    (item(31000, 2, seq=1), pl.UNSUPPORTED, "command 31000"),
    (item(16, 1, (0.5, 1.0, 0.0, NAN), seq=1), pl.UNSUPPORTED_FRAME, "frame 1"),
    (item(16, 7, (0.5, 1.0, 0.0, NAN), seq=1), pl.UNSUPPORTED_FRAME, "frame 7"),
    (item(16, 6, (0.5, 1.0, 0.0, NAN), 910_000_000, seq=1), pl.INVALID_PARAM5_X, "latitude"),
    (item(16, 6, (0.5, 1.0, 0.0, NAN), LAT, -1_900_000_000, seq=1), pl.INVALID_PARAM6_Y, "longitude"),
    (item(16, 6, (0.5, 1.0, 0.0, NAN), z=NAN, seq=1), pl.INVALID_PARAM7, "altitude"),
    (item(16, 6, (NAN, 1.0, 0.0, NAN), seq=1), pl.INVALID_PARAM1, "param1"),
    (item(5001, 5, (4.0, 0, 0, 0), seq=1), pl.UNSUPPORTED, "fence"),  # a fence vertex in a mission (PX4: UNSUPPORTED)
]


@pytest.mark.parametrize("bad,code,needle", BAD_ITEMS)
@pytest.mark.parametrize("is_int", [True, False], ids=["int", "float"])
def test_a_bad_item_ends_the_upload_with_its_code_and_keeps_the_plan(vehicle, proto, gcs, bad, code, needle,
                                                                     is_int):
    old = loaded(vehicle, gcs)
    items = mavsdk_mission()[:1] + [bad] + mavsdk_mission()[2:4]
    gcs.send(gcs.count(len(items)))
    gcs.send(gcs.item(items[0], is_int))
    acked(gcs.send(gcs.item(bad, is_int)), code, 0)
    assert vehicle.plans[0] is old and proto.state == "idle"
    assert any(needle in e and "kept" in e for e in proto.events)
    # AND the next item finds no transfer
    acked(gcs.send(gcs.item(items[2], is_int)), pl.ERROR)
    assert vehicle.plans[0] is old


def test_nan_coordinates_in_float_mode_are_invalid_params(vehicle, gcs):
    gcs.send(gcs.count(1))
    acked(gcs.send(gcs.item(item(16, 6, (0.5, 1.0, 0, NAN), pl.UNSET_INT, pl.UNSET_INT), False)), pl.INVALID_PARAM5_X)
    gcs.send(gcs.count(1))
    wire = m.MAVLink_mission_item_message(*VEHICLE, 0, 6, 16, 0, 1, 0.5, 1.0, 0.0, NAN, 47.0, math.inf, 10.0, 0)
    acked(gcs.send(wire), pl.INVALID_PARAM6_Y)
    assert vehicle.plans[0] == Plan(0)


@pytest.mark.parametrize("t,n", [(0, 501), (1, 129), (2, 33), (0, 65535), (1, 65535)])  # fence: 2 levels × 64
def test_more_items_than_the_limit_is_no_space(vehicle, proto, gcs, t, n):
    old = loaded(vehicle, gcs)
    acked(gcs.send(gcs.count(n, t)), pl.NO_SPACE, t)
    assert proto.state == "idle" and vehicle.plans[0] is old and vehicle.commits == [old]
    assert "at most" in proto.events[-1]


def test_the_limit_itself_fits(vehicle, gcs):
    wps = numbered([item(16, 6, (0.0, 1.0, 0.0, NAN), LAT + i, LON, 10.0) for i in range(pl.MAX_ITEMS[0])])
    acked(gcs.upload(wps), pl.ACCEPTED)
    assert len(vehicle.plans[0].items) == 500


def test_a_count_of_zero_clears_that_plan_type(vehicle, gcs):
    loaded(vehicle, gcs)
    acked(gcs.upload(mavsdk_geofence()), pl.ACCEPTED, 1)
    acked(gcs.send(gcs.count(0, 1)), pl.ACCEPTED, 1)
    assert vehicle.plans[1] == Plan(1) and len(vehicle.plans[0].items) == len(mavsdk_mission())


def test_an_unknown_mission_type_is_invalid(vehicle, gcs):
    acked(gcs.send(gcs.count(3, 7)), pl.INVALID, 7)
    acked(gcs.send(m.MAVLink_mission_request_list_message(*VEHICLE, 7)), pl.INVALID, 7)
    acked(gcs.send(m.MAVLink_mission_clear_all_message(*VEHICLE, 7)), pl.INVALID, 7)


def test_a_second_ground_station_is_refused_while_the_first_uploads(vehicle, proto, gcs):
    other = Gcs(proto, sysid=246, compid=190, link=1)
    items = mavsdk_mission()
    gcs.send(gcs.count(len(items)))
    gcs.send(gcs.item(items[0]))
    # WHEN another station starts an upload (or sends an item) THEN it gets ERROR on its own link
    other.now = gcs.now
    acked(other.send(other.count(2)), pl.ERROR, 0)
    acked(other.send(other.item(items[1])), pl.ERROR)
    assert other.send(m.MAVLink_mission_request_list_message(*VEHICLE, 0)) == []  # busy: ignored (PX4)
    # AND the first goes on to the end
    out = gcs.send(gcs.item(items[1]))
    for it in items[2:]:
        out = gcs.send(gcs.item(it))
    acked(out, pl.ACCEPTED)
    assert same(vehicle.plans[0].items, items)


def test_the_same_station_repeating_its_count_before_item_0_restarts_and_after_it_is_busy(vehicle, gcs):
    assert only(gcs.send(gcs.count(3)), "MISSION_REQUEST_INT").seq == 0
    assert only(gcs.send(gcs.count(2)), "MISSION_REQUEST_INT").seq == 0  # our request was lost: again
    gcs.send(gcs.item(mavsdk_mission()[0]))
    acked(gcs.send(gcs.count(2)), pl.ERROR)  # items arrived: busy
    acked(gcs.send(gcs.item(mavsdk_mission()[1])), pl.ACCEPTED)  # the 2-item upload still completes
    assert len(vehicle.plans[0].items) == 2


def test_requests_are_retried_every_250_ms_and_the_upload_times_out_after_5_s(vehicle, proto, gcs):
    old = loaded(vehicle, gcs)
    t0 = gcs.now + 1.0
    gcs.now = t0 - 0.01
    assert only(gcs.send(gcs.count(3)), "MISSION_REQUEST_INT").seq == 0
    # WHEN no item comes THEN the request is re-sent every 250 ms, not more often
    times = []
    for k in range(1, 700):
        now = t0 + k * 0.01
        out = gcs.tick(now)
        if out:
            assert only(out, "MISSION_REQUEST_INT").seq == 0
            times.append(now)
        if proto.state == "idle":
            break
    gaps = [b - a for a, b in zip([t0] + times, times)]
    assert all(g == pytest.approx(RETRY_S, abs=0.011) for g in gaps)
    assert len(times) == pytest.approx(TIMEOUT_S / RETRY_S - 1, abs=1)
    # AND after 5 s of silence the upload ends, the old plan kept, a text for people
    assert proto.state == "idle" and now == pytest.approx(t0 + TIMEOUT_S, abs=0.011)
    assert proto.events == ["mission upload timed out, the old mission plan is kept"]
    assert vehicle.plans[0] is old
    acked(gcs.send(gcs.item(mavsdk_mission()[0])), pl.ERROR)  # too late


def test_items_keep_the_upload_alive_and_reset_the_retry(vehicle, proto, gcs):
    items = mavsdk_mission()
    gcs.send(gcs.count(len(items)))
    for it in items[:-1]:
        gcs.now += 4.0  # slow, but each item within 5 s of the last
        assert gcs.tick(gcs.now - 0.01) != [] and proto.state == "receiving"
        out = gcs.send(gcs.item(it), dt=0.0)
        assert only(out, "MISSION_REQUEST_INT").seq == it.seq + 1
        assert gcs.tick(gcs.now + 0.1) == []  # a fresh request was just sent
    acked(gcs.send(gcs.item(items[-1])), pl.ACCEPTED)


def test_a_cut_off_fence_upload_keeps_the_old_fence(vehicle, proto, gcs):
    acked(gcs.upload(mavsdk_geofence()), pl.ACCEPTED, 1)
    old = vehicle.plans[1]
    new = mavsdk_geofence()[:4]
    gcs.send(gcs.count(len(new), 1))
    for it in new[:2]:
        gcs.send(gcs.item(it))
    gcs.tick(gcs.now + TIMEOUT_S)
    assert proto.state == "idle" and vehicle.plans[1] is old
    assert proto.events == ["fence upload timed out, the old fence plan is kept"]
    # AND a complete upload that ends in the middle of a polygon is refused as a whole
    acked(gcs.upload(mavsdk_geofence()[:2], 1), pl.INVALID, 1)
    assert vehicle.plans[1] is old and any("incomplete" in e for e in proto.events)


def test_the_ground_station_can_cancel_an_upload(vehicle, proto, gcs):
    old = loaded(vehicle, gcs)
    gcs.send(gcs.count(5))
    gcs.send(gcs.item(mavsdk_mission()[0]))
    assert gcs.send(gcs.ack(pl.OPERATION_CANCELLED)) == []
    assert proto.state == "idle" and vehicle.plans[0] is old
    assert proto.events == ["mission upload cancelled by the ground station, the old mission plan is kept"]


def test_an_item_of_another_mission_type_ends_the_upload(vehicle, proto, gcs):
    gcs.send(gcs.count(2, 0))
    acked(gcs.send(gcs.item(mavsdk_geofence()[0])), pl.ERROR)
    assert proto.state == "idle" and vehicle.commits == []


def test_the_last_item_again_after_completion_is_acked_again(vehicle, proto, gcs):
    plan = loaded(vehicle, gcs)
    last = mavsdk_mission()[-1]
    a = acked(gcs.send(gcs.item(last)), pl.ACCEPTED, 0)  # the GCS missed our ACK
    if "opaque_id" in a.fieldnames:
        assert a.opaque_id == plan.opaque_id
    acked(gcs.send(gcs.item(mavsdk_mission()[3])), pl.ERROR)  # any other item: no transfer
    assert len(vehicle.commits) == 1


def test_a_plan_the_vehicle_refuses_is_acked_error_with_its_reason(vehicle, proto, gcs):
    vehicle.refusal = "home is outside the fence"
    acked(gcs.upload(mavsdk_geofence()), pl.ERROR, 1)
    assert vehicle.plans[1] == Plan(1)
    assert proto.events == ["fence upload refused: home is outside the fence; the old fence plan is kept"]


# ---------------------------------------------------------------------------------------------------- download
def test_download_serves_the_next_or_the_previous_item_and_errors_otherwise(vehicle, proto, gcs):
    loaded(vehicle, gcs)
    req = m.MAVLink_mission_request_int_message
    assert only(gcs.send(m.MAVLink_mission_request_list_message(*VEHICLE, 0)), "MISSION_COUNT").count == 16
    assert only(gcs.send(req(*VEHICLE, 0, 0)), "MISSION_ITEM_INT").seq == 0
    assert only(gcs.send(req(*VEHICLE, 0, 0)), "MISSION_ITEM_INT").seq == 0  # a repeat
    assert only(gcs.send(req(*VEHICLE, 1, 0)), "MISSION_ITEM_INT").seq == 1
    acked(gcs.send(req(*VEHICLE, 5, 0)), pl.ERROR, 0)  # a jump: the download ends
    assert proto.state == "idle"
    assert gcs.send(req(*VEHICLE, 2, 0)) == []  # a request while idle is ignored


def test_a_request_past_the_end_or_of_another_type_ends_the_download(vehicle, proto, gcs):
    acked(gcs.upload(mavsdk_rally()), pl.ACCEPTED, 2)
    req = m.MAVLink_mission_request_int_message
    gcs.send(m.MAVLink_mission_request_list_message(*VEHICLE, 2))
    gcs.send(req(*VEHICLE, 0, 2))
    gcs.send(req(*VEHICLE, 1, 2))
    acked(gcs.send(req(*VEHICLE, 2, 2)), pl.ERROR, 2)
    gcs.send(m.MAVLink_mission_request_list_message(*VEHICLE, 2))
    acked(gcs.send(req(*VEHICLE, 0, 0)), pl.ERROR, 0)
    assert proto.state == "idle"


def test_an_empty_plan_downloads_as_count_zero(proto, gcs):
    for t in (0, 1, 2):
        c = only(gcs.send(m.MAVLink_mission_request_list_message(*VEHICLE, t)), "MISSION_COUNT")
        assert (c.count, c.mission_type) == (0, t)
        if "opaque_id" in c.fieldnames:
            assert c.opaque_id == 0
        assert proto.state == "idle"


def test_download_count_carries_the_plan_id_when_the_dialect_has_it(vehicle, gcs):
    plan = loaded(vehicle, gcs)
    c = only(gcs.send(m.MAVLink_mission_request_list_message(*VEHICLE, 0)), "MISSION_COUNT")
    assert c.count == len(plan.items)
    assert getattr(c, "opaque_id", plan.opaque_id) == plan.opaque_id


def test_a_download_is_a_snapshot_and_times_out(vehicle, proto, gcs):
    plan = loaded(vehicle, gcs)
    gcs.send(m.MAVLink_mission_request_list_message(*VEHICLE, 0))
    vehicle.plans[0] = Plan(0)  # the vehicle changes its plan meanwhile
    got = only(gcs.send(m.MAVLink_mission_request_int_message(*VEHICLE, 0, 0)), "MISSION_ITEM_INT")
    assert bits(got) == bits(gcs.item(plan.items[0]))
    assert gcs.tick(gcs.now + TIMEOUT_S - 0.01) == [] and proto.state == "sending"
    gcs.tick(gcs.now + 0.02)
    assert proto.state == "idle" and proto.events == ["mission download timed out"]


def test_a_download_of_every_item_without_the_final_ack_ends_quietly(vehicle, proto, gcs):
    # GIVEN a station that asks for every fence item and never ACKs (MAVProxy's `fence list` does so)
    acked(gcs.upload(mavsdk_geofence()), pl.ACCEPTED, 1)
    gcs.send(m.MAVLink_mission_request_list_message(*VEHICLE, 1))
    for seq in range(len(mavsdk_geofence())):
        only(gcs.send(m.MAVLink_mission_request_int_message(*VEHICLE, seq, 1)), "MISSION_ITEM_INT")
    # WHEN the timeout passes THEN the download ends without a "timed out" (the station has the whole plan)
    gcs.tick(gcs.now + TIMEOUT_S + 0.01)
    assert proto.state == "idle" and not any("timed out" in e for e in proto.events), proto.events


def test_a_second_station_asking_for_a_download_during_one_is_ignored(vehicle, proto, gcs):
    loaded(vehicle, gcs)
    other = Gcs(proto, sysid=246, link=1)
    gcs.send(m.MAVLink_mission_request_list_message(*VEHICLE, 0))
    assert other.send(m.MAVLink_mission_request_list_message(*VEHICLE, 0)) == []
    assert other.send(m.MAVLink_mission_request_int_message(*VEHICLE, 0, 0)) == []
    acked(other.send(other.count(1)), pl.ERROR)
    assert "already active" in proto.events[0]
    assert len(gcs.download(0)) == 16  # the first restarts its own download at will


# ------------------------------------------------------------------------------------------ clear, set current
@pytest.mark.parametrize("t,cleared", [(0, {0}), (1, {1}), (2, {2}), (255, {0, 1, 2})])
def test_clear_all_commits_empty_plans_and_echoes_the_type(vehicle, gcs, t, cleared):
    loaded(vehicle, gcs)
    gcs.upload(mavsdk_geofence())
    gcs.upload(mavsdk_rally())
    acked(gcs.send(m.MAVLink_mission_clear_all_message(*VEHICLE, t)), pl.ACCEPTED, t)
    assert {k for k, p in vehicle.plans.items() if not p.items} == cleared


def test_clear_during_a_transfer_is_ignored_and_a_refused_clear_is_an_error(vehicle, proto, gcs):
    plan = loaded(vehicle, gcs)
    gcs.send(gcs.count(3))
    assert gcs.send(m.MAVLink_mission_clear_all_message(*VEHICLE, 0)) == []
    assert vehicle.plans[0] is plan and "ignored" in proto.events[-1]
    gcs.send(gcs.ack(pl.OPERATION_CANCELLED))
    vehicle.refusal = "armed in a mission"
    acked(gcs.send(m.MAVLink_mission_clear_all_message(*VEHICLE, 0)), pl.ERROR, 0)
    assert vehicle.plans[0] is plan and proto.events[-1] == "mission clear refused: armed in a mission"


def test_set_current_asks_the_vehicle_and_answers_nothing(vehicle, proto, gcs):
    loaded(vehicle, gcs)
    assert gcs.send(m.MAVLink_mission_set_current_message(*VEHICLE, 3)) == []
    assert vehicle.current == [3] and proto.events == []
    assert gcs.send(m.MAVLink_mission_set_current_message(*VEHICLE, 16)) == []  # out of range
    assert vehicle.current == [3] and "16" in proto.events[-1]
    vehicle.refusal = "not in a mission"
    assert gcs.send(m.MAVLink_mission_set_current_message(*VEHICLE, 2)) == []
    assert proto.events[-1] == "MISSION_SET_CURRENT 2 refused: not in a mission"


# ---------------------------------------------------------------------------------------------------- addressing
@pytest.mark.parametrize("target,handled", [((1, 1), True), ((1, 0), True), ((1, 190), True), ((2, 1), False),
                                            ((0, 0), False), ((1, 2), False)])
def test_only_messages_for_this_vehicle_are_handled(vehicle, proto, target, handled):
    g = Gcs(proto)
    out = g.send(m.MAVLink_mission_count_message(*target, 0, 0))
    assert (out != []) == handled
    assert (g.send(m.MAVLink_mission_request_list_message(*target, 0)) != []) == handled


def test_other_messages_are_ignored(proto, gcs):
    assert gcs.send(m.MAVLink_heartbeat_message(6, 8, 0, 0, 4, 3)) == []
    assert gcs.send(m.MAVLink_mission_item_reached_message(3)) == []
    assert proto.state == "idle"


def test_replies_go_back_on_the_link_of_the_request(vehicle, proto):
    g3 = Gcs(proto, link=3)
    assert only(g3.send(g3.count(1)), "MISSION_REQUEST_INT").target_system == 245
    assert all(o.link == 3 for o in proto.tick(g3.now + RETRY_S))


def test_a_fence_is_committed_as_the_vehicle_keeps_it_so_the_same_upload_again_changes_nothing(vehicle, gcs):
    # GIVEN MAVSDK's geofence with its fence levels not set (param3 NaN) and a vertex count of 3.4 on the triangle
    items = [it._replace(param3=NAN, param1=3.4 if it.command == 5002 else it.param1) for it in mavsdk_geofence()]
    acked(gcs.upload(items), pl.ACCEPTED, 1)
    # THEN the committed plan is the kept one (level 0, count 3): its id is what a download reports
    kept = vehicle.plans[1]
    assert {it.param3 for it in kept.items} == {0.0} and {it.param1 for it in kept.items if it.command == 5002} == {3.0}
    assert kept == pl.normalised(kept)
    # AND the same upload again is the plan in force: nothing is committed a second time
    n = len(vehicle.commits)
    acked(gcs.upload(items), pl.ACCEPTED, 1)
    assert len(vehicle.commits) == n
