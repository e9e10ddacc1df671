"""The ground-station link as a pre-arm check (PX4: "No connection to the GCS" when NAV_DLL_ACT needs one), on the
in-process vehicle, which has no ground station. GIVEN / WHEN / THEN."""
from __future__ import annotations

from trirotor_sitl.inprocess import InProcessSitl


def test_a_link_loss_action_without_a_ground_station_refuses_arming_by_name():
    # GIVEN NAV_DLL_ACT 2 (return on link loss) and no ground station ever heard
    s = InProcessSitl(seed=2, params={"NAV_DLL_ACT": 2})
    s.run(25.0)
    # THEN arming is refused, naming the link; with NAV_DLL_ACT 0 (PX4's default) the link is not required
    why = s.vehicle.requests.arm(False).reason
    assert "no connection to the ground station (NAV_DLL_ACT 2 needs one)" in why, why
    s.vehicle.set_param("NAV_DLL_ACT", 0)
    assert s.vehicle.prearm_failures() == []
