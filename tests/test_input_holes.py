"""Input that once answered 500 or was taken for what it is not (issue 22, findings 6 and 7),
each refused by name against the real server, over real sockets, at no cost: the loop keeps
ticking, nothing changes, no mission starts, and the connection that sent it stays open."""

import json
import socket
import time

import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from tests.stations import reset, running
from tests.waiting import recv_type

pytestmark = pytest.mark.station

JSON = {"content-type": "application/json"}
YAML = {"content-type": "application/yaml"}


@pytest.fixture(scope="module")
def station():
    yield from running(time_scale=10.0)


@pytest.fixture()
def api(station):
    yield station.client
    reset(station.client)


def refusal(r, status: int = 422) -> dict:
    """The one problem of a refused request, in the API's shape."""
    assert r.status_code == status, r.text
    (item,) = r.json()["detail"]
    assert set(item) == {"field", "value", "msg"}
    return item


def ticks(c) -> int:
    return c.get("/api/v1/status").json()["loop"]["ticks"]


def no_mission(c) -> None:
    """Nothing started and every mission endpoint still answers."""
    assert c.get("/api/v1/missions").json() == {"current": None, "history": []}
    assert c.get("/api/v1/missions/current").status_code == 404
    assert c.post("/api/v1/missions/current/abort").status_code == 404


def exchange(port: int, token: str, requests: list[tuple[str, str, dict, bytes]]) -> list[int]:
    """Send ``requests`` one after the other on one keep-alive connection; their statuses. A
    connection the server drops after an answer fails the next one."""
    statuses = []
    with socket.create_connection(("127.0.0.1", port), timeout=10) as sock:
        f = sock.makefile("rb")
        for method, path, headers, body in requests:
            head = "".join(f"{k}: {v}\r\n" for k, v in headers.items())
            sock.sendall(f"{method} {path} HTTP/1.1\r\nHost: station\r\nAuthorization: Bearer {token}\r\n"
                         f"{head}Content-Length: {len(body)}\r\n\r\n".encode() + body)
            status = f.readline()
            assert status.startswith(b"HTTP/1.1 "), f"connection closed after {statuses}: {status!r}"
            length, closing = 0, False
            while (line := f.readline()) not in (b"\r\n", b""):
                name, _, value = line.decode("latin-1").partition(":")
                if name.lower() == "content-length":
                    length = int(value)
                if name.lower() == "connection" and "close" in value.lower():
                    closing = True
            f.read(length)
            statuses.append(int(status.split()[1]))
            assert not closing, f"the server closes the connection after {statuses}"
    return statuses


# --- finding 6: 5xx from input -------------------------------------------------------------------

@pytest.mark.parametrize("value,shown", [(".inf", "inf"), ("-.inf", "-inf"), (".nan", "nan"),
                                         ("1.0e+400", "inf")])
def test_a_non_finite_yaml_duration_is_refused_and_the_mission_does_not_start(station, value, shown):
    c = station.client
    text = f"name: forever\nsteps:\n  - type: hold\n    duration_s: {value}\n"
    before = ticks(c)
    for path in ("/api/v1/missions/check", "/api/v1/missions"):
        item = refusal(c.post(path, content=text, headers=YAML))
        assert item == {"field": "steps[0].duration_s", "value": shown,
                        "msg": f"steps[0].duration_s = {shown}: only finite numbers are allowed (no NaN, "
                               "Infinity or literal beyond ±1.8e308)"}
    no_mission(c)
    assert ticks(c) > before


def test_mission_times_are_bounded_so_the_time_left_is_always_a_number(station):
    c = station.client
    for step, field in (("hold\n    duration_s: 1.0e+308", "duration_s"),
                        ("hold\n    duration_s: 1\n    timeout_s: 86401", "timeout_s"),
                        ("goto\n    depth_m: 0.5\n    duration_s: 1.0e+300", "duration_s")):
        item = refusal(c.post("/api/v1/missions", content=f"name: long\nsteps:\n  - type: {step}\n", headers=YAML))
        assert item["field"] == f"steps[0].{field}" and "less than or equal to 86400" in item["msg"]
    no_mission(c)


def test_a_5000_digit_integer_in_yaml_is_refused(station):
    c = station.client
    text = "name: big\nsteps:\n  - type: hold\n    duration_s: " + "9" * 5000 + "\n"
    item = refusal(c.post("/api/v1/missions/check", content=text, headers=YAML))
    assert item["field"] == "file" and item["value"] == "upload.yaml"
    assert item["msg"].startswith("not valid YAML: a number 5000 characters long (99999999999999999999...); "
                                  "at most 40 are allowed")
    assert "line 4, column 17" in item["msg"]
    no_mission(c)


@pytest.mark.parametrize("path,body,field", [
    ("/api/v1/setpoint", '{"depth_m": 0.5, "note": "\\ud800"}', "note"),
    ("/api/v1/setpoint", '{"depth_m": 0.5, "\\udfff": 1}', "\\udfff"),
    ("/api/v1/missions/check", '{"name": "a\\ud800b", "steps": [{"type": "hold", "duration_s": 1}]}', "name"),
    ("/api/v1/missions", '{"name": "m", "steps": [{"type": "hold", "duration_s": 1, "label": "\\udc00"}]}',
     "steps[0].label"),
])
def test_a_lone_surrogate_in_any_json_string_is_refused_by_name(station, path, body, field):
    c = station.client
    method = "PUT" if path == "/api/v1/setpoint" else "POST"
    setpoint = c.get("/api/v1/setpoint").json()
    item = refusal(c.request(method, path, content=body, headers=JSON))
    assert item["field"] == field and "lone UTF-16 surrogate" in item["msg"]
    assert c.get("/api/v1/setpoint").json() == setpoint
    no_mission(c)


def test_a_lone_surrogate_in_a_yaml_mission_is_refused(station):
    c = station.client
    item = refusal(c.post("/api/v1/missions", content='name: "x\\ud800"\nsteps:\n  - {type: hold, duration_s: 1}\n',
                          headers=YAML))
    assert item == {"field": "name", "value": "x\\ud800",
                    "msg": "name holds a lone UTF-16 surrogate: strings must be valid Unicode (UTF-8)"}
    no_mission(c)


@pytest.mark.parametrize("path,headers", [("/api/v1/setpoint", JSON), ("/api/v1/missions", YAML)])
def test_bytes_that_are_not_utf8_are_refused_not_replaced(station, path, headers):
    c = station.client
    body = b'{"name": "caf\xe9", "steps": [{"type": "hold", "duration_s": 1}]}'
    item = refusal(c.request("PUT" if path == "/api/v1/setpoint" else "POST", path, content=body, headers=headers))
    assert item["value"] == "e9 22 2c 20" and "not valid UTF-8: byte 13 (0xe9) invalid continuation byte" in item["msg"]
    assert item["field"] == ("body" if headers is JSON else "file")
    no_mission(c)


def test_refused_bodies_keep_the_connection_alive(station):
    """Each 500 closed the keep-alive connection: the same connection now carries on."""
    yaml = {"content-type": "application/yaml"}
    statuses = exchange(station.port, station.token, [
        ("POST", "/api/v1/missions", yaml, b"name: m\nsteps:\n  - {type: hold, duration_s: .inf}\n"),
        ("POST", "/api/v1/missions/check", yaml,
         b"name: m\nsteps:\n  - {type: hold, duration_s: " + b"9" * 5000 + b"}\n"),
        ("PUT", "/api/v1/setpoint", JSON, b'{"depth_m": 0.5, "x": "\\ud800"}'),
        ("POST", "/api/v1/missions/check", JSON,
         b'{"name": "\\ud800", "steps": [{"type": "hold", "duration_s": 1}]}'),
        ("GET", "/api/v1/missions", {}, b""),
    ])
    assert statuses == [422, 422, 422, 422, 200]


# --- finding 7: lax input ------------------------------------------------------------------------

@pytest.mark.parametrize("value", ["yes", "true", 1, 0, "on"])
def test_a_boolean_must_be_a_json_boolean(api, value):
    item = refusal(api.put("/api/v1/modes", json={"auto_depth": value}))
    assert item["field"] == "auto_depth" and item["value"] == value and "valid boolean" in item["msg"]
    assert api.get("/api/v1/modes").json() == {"auto_depth": False, "auto_heading": False}


@pytest.mark.parametrize("value", [True, False, "1", "0.5"])
def test_a_number_must_be_a_json_number(api, value):
    before = api.get("/api/v1/setpoint").json()
    item = refusal(api.put("/api/v1/setpoint", json={"depth_m": value}))
    assert item["field"] == "depth_m" and item["value"] == value and "valid number" in item["msg"]
    assert api.get("/api/v1/setpoint").json() == before
    gains = api.get("/api/v1/gains").json()
    item = refusal(api.put("/api/v1/gains/depth", json={**gains["depth"], "b_p": value}))
    assert item["field"] == "b_p"
    assert api.get("/api/v1/gains").json() == gains
    # an integer is a number
    assert api.put("/api/v1/setpoint", json={"depth_m": 1}).json()["depth_m"] == 1.0


def test_a_yaml_mission_takes_no_boolean_for_a_depth(station):
    text = "name: m\nsteps:\n  - {type: goto, depth_m: yes}\n"
    item = refusal(station.client.post("/api/v1/missions/check", content=text, headers=YAML))
    assert item["field"] == "steps[0].depth_m" and item["value"] is True
    no_mission(station.client)


@pytest.mark.parametrize("field,value,allowed", [
    ("b_p", 1e308, "[0.001, 10000]"), ("b_d", 1e-320, "[0.001, 10000]"), ("b_p", 0.0, "[0.001, 10000]"),
    ("d_p", 1e-9, "[0.0001, 1000] (null for inf)"), ("d_d", 1e6, "[0.0001, 1000] (null for inf)"),
    ("k_i", 1e5, "[0, 10000]"), ("i_limit", 1e300, "[0, 10000]"),
])
def test_gains_outside_what_a_thruster_can_mean_are_refused_with_the_range_and_why(api, field, value, allowed):
    gains = api.get("/api/v1/gains").json()
    item = refusal(api.put("/api/v1/gains/yaw", json={**gains["yaw"], field: value}))
    assert item["field"] == field and item["value"] == value
    assert item["msg"].startswith(f"{field} = {value} is outside the allowed range {allowed}: ")
    assert api.get("/api/v1/gains").json() == gains
    # the same bounds hold in a mission file
    step = {"type": "gains", "yaw": {**gains["yaw"], field: value}}
    r = api.post("/api/v1/missions/check", json={"name": "m", "steps": [step]})
    assert refusal(r)["field"] == f"steps[0].yaw.{field}"


def test_the_gain_bounds_themselves_are_accepted(api):
    g = {"b_p": 1e4, "d_p": 1e-4, "mu_p": 0.0, "b_d": 1e-3, "d_d": 1e3, "mu_d": 1.0, "k_i": 1e4, "i_limit": 1e4}
    assert api.put("/api/v1/gains/depth", json=g).json()["depth"] == g
    schema = api.get("/api/v1/schema").json()["gains"]["axes"]["depth"]["fields"]
    assert (schema["b_p"]["minimum"], schema["b_p"]["maximum"]) == (1e-3, 1e4)
    d_d = schema["d_d"]
    assert (d_d["minimum"], d_d["maximum"], d_d["type"]) == (1e-4, 1e3, ["number", "null"])


def test_a_telemetry_rate_too_slow_to_be_live_is_refused_and_the_stream_goes_on(station):
    with connect(station.ws_url("observer", name="slow")) as ws:
        json.loads(ws.recv(timeout=5))
        ws.send(json.dumps({"type": "rate", "hz": 1e-300}))
        (item,) = recv_type(ws, "error")["detail"]
        assert item == {"field": "hz", "value": 1e-300, "msg": "hz = 1e-300 is outside the allowed range [0.1, 20] Hz "
                        "(at least a sample every 10 s, at most the control rate)"}
        recv_type(ws, "telemetry")
        recv_type(ws, "telemetry")  # still at the rate it had
        ws.send(json.dumps({"type": "rate", "hz": 0.1}))  # the bound itself is taken
        ws.send(json.dumps({"type": "rate", "hz": 20}))
        t0 = time.monotonic()
        recv_type(ws, "telemetry")
        with pytest.raises(AssertionError, match="no error"):
            recv_type(ws, "error", timeout=0.5)
        assert time.monotonic() - t0 < 5


@pytest.mark.parametrize("frame,code,field,words", [
    ('{"type": "\\ud800"}', 1007, "type", "lone UTF-16 surrogate"),
    ('{"type": "input", "heave": NaN}', 1008, "heave", "only finite numbers"),
    ('{"type": "rate", "hz": 1e999}', 1008, "hz", "only finite numbers"),
], ids=["surrogate", "nan", "overflow"])
def test_websocket_values_no_field_can_take_close_the_socket(station, frame, code, field, words):
    with connect(station.ws_url("pilot", name="hostile")) as ws:
        json.loads(ws.recv(timeout=5))
        ws.send(frame)
        (item,) = recv_type(ws, "error")["detail"]
        assert item["field"] == field and words in item["msg"]
        with pytest.raises(ConnectionClosed):
            while True:
                ws.recv(timeout=5)
        assert ws.close_code == code
    assert station.client.get("/api/v1/status").json()["armed"] is False


def test_two_x_gcs_client_headers_are_refused_naming_the_header(station):
    c = station.client
    with connect(station.ws_url("pilot", name="alice")) as a:
        secret = json.loads(a.recv(timeout=5))["client_secret"]
        assert c.post("/api/v1/control/take", headers={"X-GCS-Client": secret}).json()["you_hold"] is True
        for values in ((secret, "guess"), ("guess", secret), (secret, secret)):
            r = c.post("/api/v1/arm", headers=[("X-GCS-Client", v) for v in values])
            item = refusal(r, 400)
            assert item["field"] == "X-GCS-Client" and item["value"] == "2 headers"
            assert "sent 2 times" in item["msg"]
        assert c.get("/api/v1/status").json()["armed"] is False
        # one header with the secret acts as alice
        assert c.post("/api/v1/disarm", headers={"X-GCS-Client": secret}).status_code == 200


def test_the_lease_never_moves_to_an_observers_connection(station):
    c = station.client
    with connect(station.ws_url("pilot", name="alice")) as a, connect(station.ws_url("observer", name="olga")) as o:
        ha, ho = json.loads(a.recv(timeout=5)), json.loads(o.recv(timeout=5))
        assert ho["role"] == "observer"
        assert c.post("/api/v1/control/take", headers={"X-GCS-Client": ha["client_secret"]}).json()["you_hold"]
        as_olga = {"X-GCS-Client": ho["client_secret"]}
        for method, path, body in (("POST", "/api/v1/control/take", {"name": "olga"}),
                                   ("POST", "/api/v1/arm", None), ("PUT", "/api/v1/modes", {"auto_depth": True}),
                                   ("POST", "/api/v1/control/release", None), ("GET", "/api/v1/control", None)):
            r = c.request(method, path, json=body, headers=as_olga)
            assert r.status_code == 403, (path, r.text)
            assert r.json()["detail"] == ("X-GCS-Client is the secret of an observer's websocket; a pilot's token "
                                          "acts only as a pilot's dashboard")
        holder = c.get("/api/v1/control").json()["holder"]
        assert holder["client_id"] == ha["client_id"]
        status = c.get("/api/v1/status").json()
        assert status["armed"] is False and status["modes"]["auto_depth"] is False
        # alice lets go: still no way for olga's connection to hold it
        assert c.post("/api/v1/control/release", headers={"X-GCS-Client": ha["client_secret"]}).status_code == 200
        assert c.post("/api/v1/control/take", headers=as_olga).status_code == 403
        assert c.get("/api/v1/control").json()["holder"] is None


def test_a_credential_sent_twice_is_refused_naming_it(station):
    import httpx

    tok, obs = station.token, station.observer_token
    with httpx.Client(base_url=station.url, timeout=10) as raw:  # no default Authorization
        for headers, params, field in (
                ([("Authorization", f"Bearer {tok}"), ("Authorization", f"Bearer {obs}")], None, "Authorization"),
                ([("Authorization", f"Bearer {obs}"), ("Authorization", f"Bearer {tok}")], None, "Authorization"),
                ([], [("token", tok), ("token", obs)], "token")):
            r = raw.post("/api/v1/arm", headers=headers, params=params)
            item = refusal(r, 400)
            assert (item["field"], item["value"]) == (field, "2 times") and "sent 2 times" in item["msg"]
    assert station.client.get("/api/v1/status").json()["armed"] is False


@pytest.mark.parametrize("value", ["yes", "1", "True", "on"])
def test_a_query_flag_is_true_or_false_and_nothing_else(api, value):
    r = api.post("/api/v1/arm", params={"accept_vehicle_failsafes": value})
    item = refusal(r)
    assert item["field"] == "accept_vehicle_failsafes" and item["value"] == value
    assert api.get("/api/v1/status").json()["armed"] is False
    assert api.post("/api/v1/arm", params={"accept_vehicle_failsafes": "false"}).status_code == 200
