"""The Tuning tab in Chromium, against a real `gcs run`: a tuning job from start to applied
gains and a saved preset, and the guided Case 2 assistant driven to its end on the simulator."""

from pathlib import Path

import pytest
from playwright.sync_api import expect

from tests.pages import arm_and_hold_depth, new_page, open_dashboard
from tests.stations import running

pytestmark = [pytest.mark.browser, pytest.mark.station]
ARTIFACTS = Path(__file__).resolve().parents[1] / "artifacts"


@pytest.fixture(scope="module")
def station():
    yield from running(time_scale=10.0, timeout=180.0)


@pytest.fixture()
def page(browser, station):
    with new_page(browser, height=1000) as pg:
        open_dashboard(pg, station, timeout_ms=30000)
        yield pg


def test_a_tuning_job_from_the_page_to_the_station(page, station):
    page.locator("#tab-tuning").click()
    expect(page.locator("#panel-tuning")).to_be_visible()
    expect(page.locator("#panel-gains")).to_be_hidden()
    page.locator("#tuning-objective").select_option("pareto")
    page.locator("#tuning-trials").fill("20")
    # every state and text the status line shows, as it shows them: a short job may be running
    # for less time than a poll takes, and the page must still have said so
    page.evaluate("""() => {
      const st = document.getElementById('tuning-status');
      window.seenStatus = [];
      new MutationObserver(() => window.seenStatus.push([st.dataset.state, st.textContent]))
        .observe(st, {attributes: true, childList: true, characterData: true, subtree: true});
    }""")
    page.locator("#tuning-start").click()
    status = page.locator("#tuning-status")
    expect(status).to_have_attribute("data-state", "done", timeout=600000)
    seen = page.evaluate("window.seenStatus")
    states = [s for s, _ in seen]
    first_running, first_done = states.index("running"), states.index("done")
    assert states[0] == "queued" and first_running < first_done, states
    assert set(states[first_running:first_done]) == {"running"}, states
    assert all("ETA" in text for s, text in seen if s in ("queued", "running")), seen
    assert page.locator("#tuning-progress").evaluate("p => [p.value, p.max]") == [20, 20]
    assert int(page.locator("#tuning-convergence").get_attribute("data-points")) == 20
    assert int(page.locator("#tuning-front").get_attribute("data-points")) >= 1
    # the candidates, best first, beside the gains in force, with the response of the chosen one
    expect(page.locator("[data-testid=tuning-candidate-0]")).to_be_visible(timeout=300000)
    expect(page.locator("[data-testid=tuning-candidate-current]")).to_be_visible()
    objectives = [float(x) for x in page.locator("#tuning-candidates tbody tr[data-objective]")
                  .evaluate_all("rows => rows.map(r => r.dataset.objective)")]
    assert objectives == sorted(objectives) and len(objectives) >= 1
    expect(page.locator("#tuning-response")).to_have_attribute("data-series", "3")
    # apply: what changes is shown first, then the station has the candidate's depth gains
    before = station.client.get("/api/v1/gains").json()
    page.locator("#tuning-apply").click()
    expect(page.locator("#tuning-diff")).to_be_visible()
    assert page.locator("#tuning-diff-table tr.changed").count() >= 1
    cand = page.evaluate("window.gcs.tuning.candidates[0].gains")
    page.locator("#tuning-apply-confirm").click()
    expect(page.locator("#tuning-message")).to_contain_text("applied", timeout=10000)
    after = station.client.get("/api/v1/gains").json()
    assert after["depth"] == {**before["depth"], **cand["depth"]} and after["yaw"] == before["yaw"]
    # save it as a preset, put the paper's gains back, and apply the preset from the page
    page.locator("#tuning-preset-name").fill("tuned-depth")
    page.locator("#tuning-save-preset").click()
    expect(page.locator("#tuning-user-presets")).to_have_value("tuned-depth", timeout=10000)
    assert station.client.get("/api/v1/gains/user-presets").json()["tuned-depth"]["depth"] == after["depth"]
    page.locator("#tab-gains").click()
    page.locator("#gains-preset-case2").click()  # Table 4 back, then the preset from the Tuning tab
    expect(page.locator("#gains-preset-case2")).to_have_attribute("aria-pressed", "true", timeout=10000)
    page.locator("#tab-tuning").click()
    page.locator("#tuning-apply-preset").click()
    expect(page.locator("#tuning-message")).to_contain_text("preset tuned-depth applied", timeout=10000)
    assert station.client.get("/api/v1/gains").json()["depth"] == after["depth"]


@pytest.mark.slow
def test_the_guided_assistant_driven_to_its_end(page, station):
    c = station.client
    c.post("/api/v1/gains/preset", json={"name": "paper-case2"})
    station.client.post("/api/v1/control/release")
    page.evaluate("window.gcs.socket.setRate(5)")  # about the assistant, not the charts
    arm_and_hold_depth(page, 0.5)
    station.wait_for(lambda t: abs(t["depth_m"] - 0.5) < 0.01, timeout=60)
    page.locator("#tab-tuning").click()
    page.locator("#guided-setpoint").fill("0.5")
    page.locator("#guided-start").click()
    state = page.locator("#guided-state")
    expect(page.locator("#guided-rule")).to_contain_text("0.01 m")
    expect(state).to_have_attribute("data-state", "ready", timeout=60000)
    expect(page.locator("#guided-value")).to_have_value("5")
    steps = 0
    while True:
        expect(state).to_have_attribute("data-state", "ready", timeout=120000)
        if page.locator("#guided-proposal").get_attribute("data-phase") == "done":
            page.locator("#guided-accept").click()
            break
        page.locator("#guided-accept").click()
        steps += 1
        expect(page.locator(f"[data-testid=guided-step-{steps}]")).to_be_visible(timeout=120000)
        assert steps < 40, "the assistant does not end"
    expect(state).to_have_attribute("data-state", "finished", timeout=60000)
    rows = page.locator("#guided-steps tbody tr")
    assert rows.count() == steps
    # the raise of b_p stopped at the first sustained oscillation, shown in the table
    sustained = page.locator("#guided-steps tbody tr[data-phase=raise_b_p][data-sustained=true]")
    assert sustained.count() == 1
    assert "s" in sustained.locator("td").nth(4).inner_text()  # its period
    final = c.get("/api/v1/gains").json()["depth"]
    session = c.get("/api/v1/tuning/guided").json()
    assert session["state"] == "finished" and final["mu_p"] < final["mu_d"]
    page.screenshot(path=str(ARTIFACTS / "tuning-guided.png"))


def test_an_observer_sees_the_tuning_tab_locked(browser, station):
    ctx = browser.new_context(viewport={"width": 1500, "height": 1000})
    pg = ctx.new_page()
    try:
        pg.goto(f"{station.url}/?token={station.observer_token}")
        expect(pg.locator("#status-ws")).to_have_attribute("data-state", "open", timeout=30000)
        pg.locator("#tab-tuning").click()
        for hook in ("tuning-start", "tuning-save-preset", "tuning-apply-confirm", "guided-start", "guided-abort"):
            expect(pg.locator(f"#{hook}")).to_have_attribute("data-locked", "observer", timeout=10000)
        expect(pg.locator("#tuning-start")).to_be_disabled()
    finally:
        ctx.close()
