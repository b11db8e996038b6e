"""The companion's supervisor without sockets: one test per reason it may refuse to command.

Every test drives :class:`uavguide.link.supervisor.Supervisor` with the inputs a guidance
cycle gives it and checks the decision and the notice, never the wording alone."""

import pytest

from uavguide.geometry.geodesy import ned_to_geodetic
from uavguide.link import protocol as P
from uavguide.link.supervisor import HOME_WAIT_S, RETURN_REQUESTS_MAX, Failsafe, Geofence, Supervisor

HOME = (53.2194, 6.5665, 10.0)
GUIDED = P.ARDUPLANE_GUIDED
FBWA = P.ARDUPLANE_MODES["FBWA"]
RTL = P.ARDUPLANE_MODES["RTL"]


def _sup(**kw):
    kw.setdefault("take_control", True)
    return Supervisor(kw.pop("profile", P.Profile.ARDUPILOT), mission_home=HOME, **kw)


def _begin(sup, vt=0.0, *, armed=True, mode=GUIDED, status=P.MAV_STATE_ACTIVE, home=HOME, origin=None):
    return sup.begin_cycle(vt, armed=armed, guided=sup.in_guided(mode), custom_mode=mode, system_status=status,
                           vehicle_home=home, ekf_origin=origin)


def _decide(sup, vt=0.0, wall=0.0, *, n=0.0, e=0.0, alt=50.0, ok=True, armed=True, mode=GUIDED):
    return sup.decide(vt, wall, north_m=n, east_m=e, altitude_m=alt, command_ok=ok, armed=armed,
                      guided=sup.in_guided(mode), custom_mode=mode)


def _fs(decision):
    return [(n.name, n.active) for n in decision.notices if n.failsafe]


def _in_control(sup):
    _begin(sup)
    d = _decide(sup)
    assert d.send and sup.in_control
    return sup


def test_a_vehicle_in_guided_with_a_good_command_is_commanded():
    sup = _sup()
    d = _begin(sup)
    assert d.request_home and not d.idle and sup.home_ok
    d = _decide(sup)
    assert d.send and sup.in_control and [n.name for n in d.notices] == ["control"]
    assert sup.status == "completed"


def test_vehicle_emergency_ends_the_flight_at_once():
    sup = _in_control(_sup())
    d = _begin(sup, 1.0, status=P.MAV_STATE_EMERGENCY)
    assert d.idle and sup.end_now and not sup.in_control
    assert _fs(d) == [("VEHICLE_EMERGENCY", True)] and sup.status == "vehicle_emergency"
    # said once, not every cycle after
    assert _fs(_begin(sup, 1.1, status=P.MAV_STATE_EMERGENCY)) == []


def test_a_critical_but_flying_vehicle_is_not_an_emergency():
    sup = _in_control(_sup())
    d = _begin(sup, 1.0, status=P.MAV_STATE_CRITICAL)
    assert not d.idle and not sup.end_now


def test_home_far_from_the_missions_is_refused():
    far = ned_to_geodetic(0.0, 700e3, 0.0, *HOME)          # 700 km east
    sup = _sup(home_limit_m=1000.0)
    d = _begin(sup, home=tuple(float(v) for v in far))
    assert d.idle and sup.end_now and sup.status == "home_mismatch"
    assert _fs(d) == [("HOME_MISMATCH", True)] and "700.0 km" in d.notices[-1].detail
    assert not sup.home_ok


def test_home_within_the_limit_is_accepted_and_a_limit_of_zero_is_not():
    near = tuple(float(v) for v in ned_to_geodetic(300.0, 400.0, 0.0, *HOME))    # 500 m away
    sup = _sup(home_limit_m=600.0)
    assert not _begin(sup, home=near).idle and sup.home_ok
    strict = _sup(home_limit_m=499.0)
    assert _begin(strict, home=near).idle and strict.status == "home_mismatch"


def test_no_home_waits_then_refuses():
    sup = _sup()
    d = _begin(sup, 0.0, home=None)
    assert d.request_home and not d.idle and not sup.home_ok
    assert [n.name for n in d.notices] == ["waiting"]
    assert not _decide(sup).send                     # waiting for the home, never commanding
    assert not _begin(sup, HOME_WAIT_S - 0.1, home=None).idle
    d = _begin(sup, HOME_WAIT_S + 0.1, home=None)
    assert d.idle and _fs(d) == [("HOME_MISMATCH", True)]


def test_the_ekf_origin_stands_in_for_home_but_not_with_home_vehicle():
    sup = _sup()
    assert not _begin(sup, home=None, origin=HOME).idle and sup.home_ok
    veh = _sup(home_mode="vehicle")
    _begin(veh, 0.0, home=None, origin=HOME)
    assert not veh.home_ok                          # --home vehicle needs HOME_POSITION itself
    assert _begin(veh, HOME_WAIT_S + 1, home=None, origin=HOME).idle


def test_home_vehicle_accepts_any_distance():
    far = tuple(float(v) for v in ned_to_geodetic(0.0, 700e3, 0.0, *HOME))
    sup = _sup(home_mode="vehicle", home_limit_m=10.0)
    assert not _begin(sup, home=far).idle and sup.home_ok


@pytest.mark.parametrize("armed, mode", [(False, GUIDED), (True, FBWA)])
def test_disarm_or_a_mode_change_ends_control_for_good(armed, mode):
    sup = _in_control(_sup())
    d = _begin(sup, 1.0, armed=armed, mode=mode)
    assert _fs(d) == [("MODE_CHANGED", True)] and sup.status == "mode_changed"
    assert not sup.in_control and sup.passive_reason == Failsafe.MODE_CHANGED
    _begin(sup, 2.0)
    d = _decide(sup, 2.0, 2.0)                     # back in GUIDED, armed: still not commanding
    assert not d.send and not d.request_mode


def test_stale_telemetry_raises_and_clears_the_failsafe():
    sup = _in_control(_sup())
    d = sup.telemetry(1.0, fresh=False, started=True, implausible=None, pos_age_s=0.7, att_age_s=0.1)
    assert _fs(d) == [("TELEMETRY_STALE", True)] and sup.telemetry_failsafe == Failsafe.TELEMETRY_STALE
    assert _fs(sup.telemetry(1.1, fresh=False, started=True, implausible=None, pos_age_s=0.8,
                             att_age_s=0.2)) == []          # raised once
    d = sup.telemetry(1.2, fresh=True, started=True, implausible=None, pos_age_s=0.0, att_age_s=0.0)
    assert _fs(d) == [("TELEMETRY_STALE", False)] and sup.telemetry_failsafe is None


def test_rejected_samples_make_it_implausible_only_while_recent():
    sup = _in_control(_sup())
    d = sup.telemetry(5.0, fresh=False, started=True, implausible=(4.5, "position jump"), pos_age_s=0.6,
                      att_age_s=0.0)
    assert _fs(d) == [("TELEMETRY_IMPLAUSIBLE", True)] and "position jump" in d.notices[0].detail
    d = sup.telemetry(6.0, fresh=False, started=True, implausible=(4.5, "position jump"), pos_age_s=1.6,
                      att_age_s=0.0)
    assert _fs(d) == [("TELEMETRY_IMPLAUSIBLE", False), ("TELEMETRY_STALE", True)]


def test_no_telemetry_before_the_flight_began_is_no_failsafe():
    sup = _sup()
    d = sup.telemetry(0.0, fresh=False, started=False, implausible=None, pos_age_s=9.0, att_age_s=9.0)
    assert _fs(d) == [] and sup.telemetry_failsafe is None


@pytest.mark.parametrize("n, alt, why", [(1200.0, 50.0, "beyond the 1000 m geofence"),
                                         (0.0, 10.0, "outside the band"), (0.0, 200.0, "outside the band")])
def test_geofence_asks_for_rtl_and_stays_passive(n, alt, why):
    sup = _in_control(_sup(geofence=Geofence(1000.0, (40.0, 120.0))))
    d = _decide(sup, 1.0, 1.0, n=n, alt=alt)
    assert not d.send and d.request_return and sup.status == "geofence"
    assert _fs(d) == [("GEOFENCE", True)] and why in d.notices[0].detail
    # asked again at most once a second, at most RETURN_REQUESTS_MAX times, and not once in RTL
    asks = sum(_decide(sup, 1.0 + 0.25 * k, 1.0 + 0.25 * k, n=n, alt=alt).request_return for k in range(1, 80))
    assert asks == RETURN_REQUESTS_MAX - 1
    sup2 = _in_control(_sup(geofence=Geofence(1000.0)))
    _decide(sup2, 1.0, 1.0, n=1200.0)
    assert not _decide(sup2, 3.0, 3.0, n=1200.0, mode=RTL).request_return


def test_inside_the_fence_is_commanded():
    sup = _sup(geofence=Geofence(1000.0, (40.0, 120.0)))
    _begin(sup)
    assert _decide(sup, n=999.0, alt=41.0).send


def test_an_invalid_command_is_not_sent():
    sup = _sup()
    _begin(sup)
    d = _decide(sup, ok=False)
    assert not d.send and not sup.in_control


def test_not_armed_waits_and_says_why_once():
    sup = _sup()
    _begin(sup, armed=False)
    d = _decide(sup, armed=False)
    assert not d.send and [n.detail for n in d.notices] == ["not commanding: vehicle not armed"]
    assert _decide(sup, 0.1, 0.1, armed=False).notices == []
    assert "no heartbeat yet" in _decide(sup, 0.2, 0.2, armed=None).notices[0].detail


def test_take_control_asks_for_guided_once_a_second_and_without_it_waits():
    sup = _sup()
    _begin(sup, mode=FBWA)
    asks = [_decide(sup, 0.1 * k, 0.1 * k, mode=FBWA).request_mode for k in range(25)]
    assert sum(asks) == 3 and asks[0] and asks[10] and asks[20]
    passive = _sup(take_control=False)
    _begin(passive, mode=FBWA)
    d = _decide(passive, mode=FBWA)
    assert not d.request_mode and not d.send and "no --take-control" in d.notices[0].detail


def test_px4_streams_setpoints_before_asking_for_offboard():
    sup = _sup(profile=P.Profile.PX4)
    loiter = P.px4_custom_mode("AUTO", "LOITER")
    _begin(sup, mode=loiter)
    first = _decide(sup, 0.0, 0.0, mode=loiter)
    assert first.send and not first.request_mode          # streaming, not yet asking
    later = _decide(sup, 0.5, 0.5, mode=loiter)
    assert later.send and later.request_mode


def test_after_a_link_loss_only_the_pilot_resumes_control():
    sup = _in_control(_sup())
    assert sup.on_link_lost() is True and not sup.in_control
    sup.on_link_back()
    _begin(sup, 5.0, mode=FBWA)
    d = _decide(sup, 5.0, 5.0, mode=FBWA)
    assert not d.request_mode and not d.send and "resumes only when the pilot selects GUIDED" in d.notices[0].detail
    _begin(sup, 6.0)
    assert _decide(sup, 6.0, 6.0).send                     # the pilot chose GUIDED


def test_a_reboot_that_forgot_home_places_the_path_again():
    sup = _in_control(_sup())
    sup.on_new_clock(home_known=False)
    assert not sup.home_ok and not sup.in_control
    d = _begin(sup, 0.0, home=None)
    assert d.request_home and not d.idle
    assert not _decide(sup).send
