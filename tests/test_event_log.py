"""The event log keeps what matters: pilots reconnecting never push failsafe history out."""

from gcs.server.station import Station
from gcs.shared.clock import SteppedClock


def test_reconnecting_pilots_do_not_flush_failsafe_events(tmp_path):
    st = Station("l2rov", clock=SteppedClock(), recordings=tmp_path)
    st.record_event("link_lost", "vehicle link lost", "critical")
    st.record_event("pilot_lost", "no pilot for 5 s", "warning")
    for i in range(6000):  # 12,000 connection events: more than the whole log holds
        st.lease.connect(f"ws-{i}", f"pilot {i}")
        st.lease.release(f"ws-{i}")
    codes = [e["code"] for e in st.events]
    assert codes[:2] == ["link_lost", "pilot_lost"]
    assert len(codes) == 2 + Station.MAX_CONNECTION_EVENTS
    # the newest connection events are the ones kept, ids still increasing
    assert st.events[-1]["message"] == "pilot 5999 no longer holds control"
    ids = [e["id"] for e in st.events]
    assert ids == sorted(ids) and ids[-1] == 2 + 12_000


def test_the_log_stays_bounded_by_important_events_too(tmp_path, monkeypatch):
    monkeypatch.setattr(Station, "MAX_EVENTS", 50)
    st = Station("l2rov", clock=SteppedClock(), recordings=tmp_path)
    st.lease.connect("ws-a", "a")  # one connection event, dropped first
    for i in range(60):
        st.record_event("alarm", f"alarm {i}", "warning")
    assert len(st.events) == 50
    assert [e["message"] for e in st.events] == [f"alarm {i}" for i in range(10, 60)]
