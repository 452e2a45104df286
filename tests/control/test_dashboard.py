"""The dashboard in a real Chromium (Playwright), against a real daemon started as ``auxhil run --control``.

The daemon runs on a private virtual channel with its built-in ECU playing
the drive cycle, so the inputs move by themselves.  The page is driven only
through what a user touches (fields, buttons) and its test hooks
(``data-signal``, ``data-override``, ``data-fault``); what the server did is
read back over the API, never from the page.
"""

from __future__ import annotations

import csv
import io
import json
import os
import re
import shutil
import subprocess
import sys
import time
from collections.abc import Iterator
from pathlib import Path
from typing import Any

import httpx
import numpy as np
import pytest
from matplotlib.image import imread

sync_api = pytest.importorskip("playwright.sync_api",
                               reason="playwright is in the test extra: pip install -e '.[test]'")

ROOT = Path(__file__).resolve().parents[2]
CHROMIUM = Path("/usr/bin/chromium")
ARGS = ["--disable-gpu", "--disable-background-networking", "--disable-component-update", "--disable-sync",
        "--no-first-run"]
SCREENSHOT = ROOT / "docs" / "dashboard.png"

if not CHROMIUM.exists() and shutil.which("apt-get") is None:
    pytest.skip(f"no Chromium at {CHROMIUM} and no apt-get to install it", allow_module_level=True)


def launch_args() -> list[str]:
    """Chromium's sandbox needs user namespaces a root in a container does not have."""
    return (["--no-sandbox"] if os.geteuid() == 0 else []) + ARGS


#: the built-in ECU's cycle for these tests: the crank speed never rests (the shipped drive cycle idles for
#: 20 s around its loop point), so a displayed value must change within any 2 s
SWEEP = """\
description: "crank speed sweep for the dashboard tests"
duration_s: 8.0
fidelity: hil
config: {config}
inputs:
  engine_speed_rpm: [[0, 800], [4, 3200], [8, 800]]
  electrical_load_w: 900
"""


class Daemon:
    """``auxhil run --control 127.0.0.1:0`` on a private virtual channel; its announced URL and token."""

    def __init__(self, channel: str, scenario: Path) -> None:
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "auxhil", "run", "--control", "127.0.0.1:0", "--quiet",
             "--scenario", str(scenario), "--set", f"bus.channel={channel}"],
            cwd=ROOT, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
        )
        assert self.proc.stderr is not None
        line = self.proc.stderr.readline()
        m = re.fullmatch(r"control: (http://127\.0\.0\.1:\d+)/\?token=(\S+)\n", line)
        assert m, f"expected the control line, but got {line!r}"
        self.base, self.token = m.group(1), m.group(2)
        self.url = f"{self.base}/?token={self.token}"
        self.http = httpx.Client(base_url=self.base + "/api/v1", headers={"Authorization": f"Bearer {self.token}"},
                                 timeout=10)
        end = time.monotonic() + 20
        while self.http.get("/signals").json()["tick"] is None:
            assert time.monotonic() < end, "the daemon published no frame"
            time.sleep(0.05)

    def get(self, path: str) -> Any:
        r = self.http.get(path)
        assert r.status_code == 200, r.text
        return r.json()

    def close(self) -> None:
        self.http.close()
        self.proc.terminate()
        try:
            self.proc.communicate(timeout=20)
        except subprocess.TimeoutExpired:
            self.proc.kill()
            self.proc.communicate()


@pytest.fixture(scope="module")
def daemon(tmp_path_factory: pytest.TempPathFactory) -> Iterator[Daemon]:
    scenario = tmp_path_factory.mktemp("dash") / "sweep.yaml"
    scenario.write_text(SWEEP.format(config=ROOT / "config" / "default.yaml"))
    d = Daemon(f"dash-{os.getpid()}", scenario)
    try:
        yield d
    finally:
        d.close()


@pytest.fixture(scope="module")
def browser() -> Iterator[Any]:
    if not CHROMIUM.exists():
        pytest.fail(f"expected Chromium at {CHROMIUM}, but there is none: apt-get install -y chromium (.ci/run does)")
    with sync_api.sync_playwright() as p:
        b = p.chromium.launch(executable_path=str(CHROMIUM), args=launch_args())
        try:
            yield b
        finally:
            b.close()


class Page:
    """A fresh page at 1280x800 that records console errors and uncaught exceptions."""

    def __init__(self, browser: Any, url: str, ready: bool = True) -> None:
        self.context = browser.new_context(viewport={"width": 1280, "height": 800}, accept_downloads=True)
        self.page = self.context.new_page()
        self.errors: list[str] = []
        self.page.on("console", lambda m: self.errors.append(m.text) if m.type == "error" else None)
        self.page.on("pageerror", lambda e: self.errors.append(str(e)))
        self.page.goto(url)
        if ready:
            self.page.wait_for_selector("body[data-ready]", timeout=15000)

    def value(self, name: str) -> float:
        """The displayed number; a page shows "-" until its first values arrive, so that is waited out (5 s)."""
        locator = self.page.locator(f'[data-signal="{name}"]').first
        wait_for(lambda: (locator.text_content() or "") not in ("", "-"), 5.0, f"a first value of {name}")
        return float((locator.text_content() or "").split(" ")[0])


@pytest.fixture
def page(browser: Any, daemon: Daemon) -> Iterator[Page]:
    p = Page(browser, daemon.url)
    try:
        yield p
    finally:
        p.context.close()


def wait_for(condition: Any, timeout_s: float, what: str) -> None:
    end = time.monotonic() + timeout_s
    while not condition():
        assert time.monotonic() < end, f"expected {what} within {timeout_s} s"
        time.sleep(0.02)


def test_the_page_loads_clean_and_its_values_follow_the_ecu(page: Page) -> None:
    first = page.value("engine_speed_rpm")
    seen = {first}
    end = time.monotonic() + 2.0
    while time.monotonic() < end:
        seen.add(page.value("engine_speed_rpm"))
        time.sleep(0.1)
    assert len(seen) > 1, f"engine_speed_rpm stayed at {first} for 2 s while the ECU drives the cycle"
    # every displayed value is a number, optionally followed by its unit
    for text in page.page.locator("[data-signal]").all_text_contents():
        assert re.fullmatch(r"-?[\d.]+(e[+-]?\d+)?( \S+)?|∞|-", text), text
    assert page.errors == []


def test_an_override_on_enter_holds_the_input_and_release_hands_it_back(page: Page, daemon: Daemon) -> None:
    field = page.page.locator('input[data-override="engine_speed_rpm"]')
    field.fill("3000")
    try:
        t0 = time.monotonic()
        field.press("Enter")
        wait_for(lambda: daemon.get("/signals")["inputs"]["engine_speed_rpm"] == 3000.0, 0.5,
                 "the server to report the override of 3000 rpm")
        assert time.monotonic() - t0 < 0.5
        row = page.page.locator('tr[data-row="engine_speed_rpm"]')
        sync_api.expect(row).to_have_class(re.compile("overridden"))
        page.page.locator('[data-release="engine_speed_rpm"]').click()
        wait_for(lambda: "engine_speed_rpm" not in daemon.get("/status")["overrides"], 2.0, "the release")
        wait_for(lambda: daemon.get("/signals")["inputs"]["engine_speed_rpm"] != 3000.0, 2.0,
                 "the ECU's value back on the input")
        sync_api.expect(row).not_to_have_class(re.compile("overridden"))
        assert page.errors == []
    finally:  # the daemon is shared by the module's tests: a failure here must not leave the override to them
        daemon.http.delete("/overrides/engine_speed_rpm")


def test_every_catalogue_fault_has_a_button_that_injects_it_and_a_clear_button(page: Page, daemon: Daemon) -> None:
    catalogue = daemon.get("/faults")["catalogue"]
    assert catalogue, "the daemon offers no faults"
    for spec in catalogue:
        assert page.page.locator(f'[data-fault="{spec["name"]}"]').count() == 1, spec["name"]
    name = catalogue[0]["name"]
    page.page.locator(f'[data-fault="{name}"]').click()
    wait_for(lambda: [f["fault"] for f in daemon.get("/faults")["active"]] == [name], 2.0, f"{name} active")
    fid = daemon.get("/faults")["active"][0]["id"]
    sync_api.expect(page.page.locator(f'[data-active-fault="{name}"]')).to_be_visible()
    page.page.locator(f'[data-clear-fault="{fid}"]').click()
    wait_for(lambda: daemon.get("/faults")["active"] == [], 2.0, f"{name} cleared")
    assert page.errors == []


def test_a_refused_parameter_shows_the_servers_message_and_changes_nothing(page: Page, daemon: Daemon) -> None:
    before = daemon.get("/params")["params"]["pump.vanes"]
    seq = max([e["seq"] for e in daemon.get("/events?since=0")["events"]], default=0)
    page.page.locator("#param-search").fill("pump.vanes")
    field = page.page.locator('[data-param="pump.vanes"]')
    field.fill("-3")
    field.press("Enter")
    message = page.page.locator('[data-param-error="pump.vanes"]')
    sync_api.expect(message).not_to_be_empty()
    # the server's own words: the same refusal a direct write gets
    direct = daemon.http.put("/params", json={"pump.vanes": -3})
    assert direct.status_code == 422
    assert message.text_content() == direct.json()["error"]
    assert daemon.get("/params")["params"]["pump.vanes"] == before
    assert [e for e in daemon.get(f"/events?since={seq}")["events"] if e["kind"] == "params"] == []


@pytest.mark.parametrize("query", ["", "?token=not-the-token-at-all"])
def test_without_a_valid_token_the_page_says_so_and_writes_nothing(browser: Any, daemon: Daemon, query: str) -> None:
    seq = max([e["seq"] for e in daemon.get("/events?since=0")["events"]], default=0)
    p = Page(browser, f"{daemon.base}/{query}", ready=False)
    try:
        box = p.page.locator("#token-box")
        sync_api.expect(box).to_be_visible()
        sync_api.expect(box).to_contain_text("nothing is read or written")
        assert p.page.locator("input[data-override]").count() == 0
        assert p.page.locator("[data-fault]").count() == 0
        # the page's own write path refuses without a valid token: nothing reaches the server
        refused = p.page.evaluate("""async () => {
            const api = await import('/static/js/api.js');
            try { await api.put('/overrides/engine_speed_rpm', {value: 3000}); return 'sent'; }
            catch (err) { return err.message; }
        }""")
        assert "no valid token" in refused
        time.sleep(0.3)
        assert daemon.get(f"/events?since={seq}")["events"] == []
        assert daemon.get("/status")["overrides"] == {}
        # the token typed into the field opens the dashboard
        p.page.locator("#token-input").fill(daemon.token)
        p.page.locator("#token-input").press("Enter")
        p.page.wait_for_selector("body[data-ready]", timeout=15000)
        sync_api.expect(box).to_be_hidden()
        assert p.page.locator('input[data-override="engine_speed_rpm"]').count() == 1
    finally:
        p.context.close()


def test_a_capture_downloads_a_csv_with_the_chosen_columns(page: Page) -> None:
    chosen = ["alt_current_a", "battery_voltage_v"]
    page.page.locator("#capture-signals").select_option(chosen)
    page.page.locator("#capture-pre").fill("0")
    page.page.locator("#capture-post").fill("0.2")
    page.page.get_by_role("button", name="Start capture").click()
    button = page.page.locator("[data-download]").first
    sync_api.expect(button).to_be_enabled(timeout=10000)
    with page.page.expect_download() as info:
        button.click()
    rows = list(csv.reader(io.StringIO(Path(info.value.path()).read_text())))
    assert rows[0] == ["tick", "time_s", *chosen]
    assert len(rows) > 100  # 0.2 s of 1.6 ms frames, the trigger row included
    assert all(len(r) == 4 for r in rows[1:])
    assert page.errors == []


def test_a_layout_is_kept_across_visits_and_exports_and_imports_as_json(page: Page, tmp_path: Path) -> None:
    layout = {"version": 1, "plots": [{"signals": ["battery_voltage_v", "alt_current_a"], "window_s": 30}],
              "panels": {"panel-params": False}}
    path = tmp_path / "layout.json"
    path.write_text(json.dumps(layout))
    page.page.locator("#layout-import").set_input_files(str(path))
    chips = page.page.locator("#plot-list [data-plot-signal]")
    sync_api.expect(chips).to_have_count(2)
    page.page.reload()
    page.page.wait_for_selector("body[data-ready]", timeout=15000)
    assert chips.evaluate_all("cs => cs.map(c => c.dataset.plotSignal)") == ["battery_voltage_v", "alt_current_a"]
    assert page.page.locator("#plot-list .win").input_value() == "30"
    assert not page.page.locator("#panel-params").evaluate("d => d.open")
    with page.page.expect_download() as info:
        page.page.locator("#layout-export").click()
    exported = json.loads(Path(info.value.path()).read_text())
    assert exported["plots"] == layout["plots"] and exported["panels"]["panel-params"] is False
    path.write_text('{"plots": 3}')
    page.page.locator("#layout-import").set_input_files(str(path))
    sync_api.expect(page.page.locator("#layout-error")).to_contain_text("expected a layout")
    sync_api.expect(chips).to_have_count(2)  # the refused file changed nothing
    assert page.errors == []


def test_a_screenshot_at_1280x800_is_not_blank(page: Page, daemon: Daemon, tmp_path: Path) -> None:
    # a bench in use: one input held, one fault active, the plots a few seconds into the cycle;
    # AUXHIL_UPDATE_SCREENSHOT=1 writes it over docs/dashboard.png (else the run leaves the tree as it was)
    shot = SCREENSHOT if os.environ.get("AUXHIL_UPDATE_SCREENSHOT") == "1" else tmp_path / "dashboard.png"
    field = page.page.locator('input[data-override="electrical_load_w"]')
    field.fill("1500")
    field.press("Enter")
    name = daemon.get("/faults")["catalogue"][-1]["name"]
    page.page.locator(f'[data-fault="{name}"]').click()
    try:
        sync_api.expect(page.page.locator("[data-clear-fault]")).to_have_count(1)
        page.page.wait_for_timeout(4000)
        page.page.screenshot(path=str(shot))
    finally:
        daemon.http.delete("/overrides/electrical_load_w")
        for f in daemon.get("/faults")["active"]:
            daemon.http.delete(f"/faults/{f['id']}")
    pixels = np.asarray(imread(str(shot)))[..., :3]
    assert pixels.shape[:2] == (800, 1280)
    # a blank or single-colour page has (almost) no variance; the dashboard has text, plots and a header
    assert float(pixels.std()) > 0.1
    assert len(np.unique(pixels.reshape(-1, 3), axis=0)) > 200
    assert page.errors == []
