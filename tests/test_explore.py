"""The explorer (``dampedra explore``): the state format, one update against the library and
an independent closed form, the page's callbacks on a bare Bokeh document, and the page in
a real headless Chromium (Selenium) against a server started in-process on a free port."""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import time

import numpy as np
import pytest

import dampedra
from dampedra import Game, Player, RegionLabel
from dampedra.explore import checked_game, compute_frame, rgba_image, state_from_json, state_to_json
from dampedra.plot import COLORS

EXTENT = (-1.0, 1.0, -1.0, 1.0)


def _case2_moved() -> Game:
    g = Game.paper_case(2)
    return Game(g.attacker, g.defender, 0.8, (0.05, -0.02))


# ----------------------------------------------------------------------------- state format


def test_state_json_round_trip_and_accepted_shapes():
    g = _case2_moved()
    d = state_to_json(g)
    assert set(d) == {"attacker", "defender", "mu", "target"}
    assert d["attacker"] == {"position": list(g.attacker.position), "velocity": list(g.attacker.velocity),
                             "max_accel": 1.0}
    text = json.dumps(d)
    assert state_from_json(text) == g
    assert state_from_json({"game": d, "solution": {}}) == g  # a solution file with its state
    no_target = {k: v for k, v in d.items() if k not in ("target", "mu")}
    assert state_from_json(no_target) == Game(g.attacker, g.defender, 1.0)
    with pytest.raises(ValueError, match="'defender'"):
        state_from_json({"attacker": d["attacker"]})
    with pytest.raises(ValueError, match="max_accel"):
        state_from_json({"attacker": {"position": [0, 0], "velocity": [0, 0]}, "defender": d["defender"]})
    with pytest.raises(ValueError, match="attacker.max_accel must be below defender.max_accel"):
        state_from_json(dict(d, attacker=dict(d["attacker"], max_accel=3.0)))
    with pytest.raises(ValueError, match="not valid JSON"):
        state_from_json("{nope")


def test_checked_game_rejects_the_page_s_bad_states():
    a = ((0.5, 0.0), (0.0, 0.0), 1.0)
    d = ((-0.5, 0.0), (0.0, 0.0), 2.0)
    assert checked_game(a, d, 1.0, (0.0, 0.5)) == Game(Player(*a), Player(*d), 1.0, (0.0, 0.5))
    with pytest.raises(ValueError, match="u_A = 2.5 must be below u_D = 2"):
        checked_game(((0.5, 0.0), (0.0, 0.0), 2.5), d, 1.0, (0.0, 0.5))
    with pytest.raises(ValueError, match="attacker is on the target"):
        checked_game(a, d, 1.0, (0.5005, 0.0))
    with pytest.raises(ValueError, match="defender is on the target"):
        checked_game(a, d, 1.0, (-0.5, 0.0))
    with pytest.raises(ValueError, match="on top of each other"):
        checked_game(a, ((0.5, 1e-4), (0.0, 0.0), 2.0), 1.0, (0.0, 0.5))
    with pytest.raises(ValueError, match="damping"):
        checked_game(a, d, -1.0, (0.0, 0.5))


# ----------------------------------------------------------------------------- one update


def test_frame_gives_the_library_s_labels_and_solution():
    g = _case2_moved()
    f = compute_frame(g, EXTENT, 96)
    m = dampedra.region_map(g, EXTENT, 96, progress=False)
    assert np.array_equal(f.map.labels, m.labels)
    assert np.array_equal(f.map.in_mrr_defender, m.in_mrr_defender)
    assert f.solution == g.solve()
    # the grid labels against the per-point path of the core at the cell centres
    X, Y = np.meshgrid(m.x, m.y)
    assert np.array_equal(f.map.labels, dampedra.classify(g, np.stack([X, Y], axis=-1)))
    assert np.count_nonzero(f.map.labels == RegionLabel.R_III) > 0  # case 2 has R_III


def test_frame_isochrones_and_colours_against_closed_forms():
    g = _case2_moved()
    t = 0.37
    f = compute_frame(g, EXTENT, 64, iso_time=t)
    mu = g.damping
    p1 = (1.0 - math.exp(-mu * t)) / mu
    p2 = (t - p1) / mu
    for i, p in enumerate((g.attacker, g.defender)):
        assert f.iso_centers[i] == pytest.approx(np.add(p.position, np.multiply(p.velocity, p1)), abs=1e-14)
        assert f.iso_radii[i] == pytest.approx(p.max_accel * p2, rel=1e-13)
    # default isochrone time: the terminal time
    f0 = compute_frame(g, EXTENT, 64)
    assert f0.iso_time == f0.solution.terminal_time
    # packed RGBA bytes, little-endian R, G, B, A
    rgba = f.image.view(np.uint8).reshape(f.image.shape + (4,))
    r3 = f.map.labels == RegionLabel.R_III
    want = np.round(np.array(COLORS["R_III"]) * 255).astype(np.uint8)
    assert r3.any() and np.all(rgba[r3] == want)
    cap = (f.map.labels == RegionLabel.CAPTURE) & ~f.map.in_mrr_attacker & ~f.map.in_mrr_defender
    assert cap.any() and np.all(rgba[cap] == 255)
    assert np.array_equal(rgba_image(f.map), f.image)


# ----------------------------------------------------------------------------- page callbacks


def _explorer(tmp_path, game=None):
    pytest.importorskip("bokeh")
    from bokeh.document import Document

    from dampedra.explore.app import Explorer

    return Explorer(Document(), game or Game.paper_case(1), str(tmp_path))


def test_page_drag_slider_error_and_recovery(tmp_path):
    from dampedra.explore.app import VELOCITY_SCALE, solution_html

    ex = _explorer(tmp_path)
    g0 = ex.game
    assert ex.solution.text == solution_html(g0.solve(), ex.frame)
    # drag the attacker: the panel shows the library's solution of the moved state
    d = {k: list(v) for k, v in ex.players.data.items()}
    d["x"][0], d["y"][0] = 0.6, 0.2
    ex.players.data = d
    g1 = Game(Player((0.6, 0.2), g0.attacker.velocity, 1.0), g0.defender, 1.0)
    assert ex.game == g1
    assert ex.frame.solution == g1.solve() and ex.frame.solution != g0.solve()
    assert "%.6f" % g1.solve().value in ex.solution.text
    assert ex.tips.data["x"][0] == 0.6 + VELOCITY_SCALE * g0.attacker.velocity[0]  # the tip followed
    # drag the defender's velocity tip: its velocity changes by the drag / scale
    d = {k: list(v) for k, v in ex.tips.data.items()}
    d["x"][1] += 0.1
    ex.tips.data = d
    assert ex.game.defender.velocity[0] == pytest.approx(g0.defender.velocity[0] + 0.1 / VELOCITY_SCALE, abs=1e-12)
    assert ex.game.defender.position == g0.defender.position
    good_text, good_image, good_game = ex.solution.text, ex.img_src.data["image"][0], ex.game
    # u_A above u_D: a message, and the last valid picture stays
    ex.ua.value = 2.5
    assert "must be below u_D" in ex.message.text
    assert ex.solution.text == good_text and ex.img_src.data["image"][0] is good_image and ex.game == good_game
    # a player dropped onto the target: the same
    ex.ua.value = 1.0
    assert ex.message.text == ""
    d = {k: list(v) for k, v in ex.players.data.items()}
    d["x"][0], d["y"][0] = 0.0, 0.0
    ex.players.data = d
    assert "on the target" in ex.message.text and ex.game == good_game
    # the fine map after the drag ends
    ex.ua.value = 1.1
    assert ex.resolution == dampedra.explore.DRAG_RESOLUTION
    ex._fine()
    assert ex.frame.map.shape == (dampedra.explore.FINE_RESOLUTION,) * 2


def test_page_survives_an_internal_error(tmp_path, monkeypatch, capsys):
    import dampedra.explore.app as app

    ex = _explorer(tmp_path)
    text, game = ex.solution.text, ex.game

    def broken(*a, **k):
        raise RuntimeError("boom")

    monkeypatch.setattr(app, "compute_frame", broken)
    ex.mu.value = 0.5  # the callback raises inside: the page says so, the picture stays
    assert "internal error: RuntimeError: boom" in ex.message.text
    assert ex.solution.text == text and ex.frame.game == game and ex.game == game
    assert "RuntimeError: boom" in capsys.readouterr().err  # logged on the server
    monkeypatch.undo()
    ex.mu.value = 0.6
    assert ex.message.text == "" and ex.game.damping == 0.6 and ex.frame.game == ex.game


def test_page_map_follows_zoom_and_pan(tmp_path):
    from types import SimpleNamespace

    ex = _explorer(tmp_path)
    ex._on_ranges(SimpleNamespace(x0=0.5, x1=1.5, y0=-0.5, y1=0.5))
    assert ex.extent == (0.5, 1.5, -0.5, 0.5)
    ex._fine()
    m = ex.frame.map
    assert m.extent == (0.5, 1.5, -0.5, 0.5) and m.shape == (dampedra.explore.FINE_RESOLUTION,) * 2
    ref = dampedra.region_map(ex.game, m.extent, dampedra.explore.FINE_RESOLUTION, progress=False)
    assert np.array_equal(m.labels, ref.labels)
    updates = ex.updates
    ex._on_ranges(SimpleNamespace(x0=float("nan"), x1=1.5, y0=-0.5, y1=0.5))  # ignored
    ex._on_ranges(SimpleNamespace(x0=0.5, x1=1.5, y0=-0.5, y1=0.5))  # unchanged
    assert ex.extent == (0.5, 1.5, -0.5, 0.5) and ex.updates == updates


def test_page_takes_states_beyond_the_slider_defaults(tmp_path):
    from dampedra.explore.app import solution_html

    g = Game(Player((0.4, 2.5), (0.3, 0.0), 0.01), Player((-3.0, 0.2), (0.0, 1.0), 12.0), 0.0, (0.1, 0.1))
    ex = _explorer(tmp_path, g)
    assert ex.ua.value == 0.01 and ex.ud.value == 12.0 and ex.mu.value == 0.0
    assert ex.solution.text == solution_html(g.solve(), ex.frame)
    x0, x1, y0, y1 = ex.extent
    assert x0 < -3.0 < 0.4 < x1 and y0 < 0.1 < 2.5 < y1  # both players and the target in view


def test_page_play_follows_simulate_and_export_round_trips(tmp_path):
    ex = _explorer(tmp_path)
    ex.defender_strategy.value = "intercept"
    ex.toggle_play()
    assert "frame 1 of" in ex.status.text and ex.play_button.label == "stop"
    xs, ys = ex._markers()
    ex.live.data = dict(x=xs, y=ys)  # a pan of the view: the state did not change
    assert ex._play is not None and ex.play_button.label == "stop"
    n = len(ex._play["frames"])
    for _ in range(n + 2):
        ex._play_step()
    ref = dampedra.simulate(ex.game, "optimal", "intercept", t_max=min(20.0, 2 * ex.game.first_internal_tangency() + 1))
    assert f"frame {n} of {n}" in ex.status.text
    assert ref.ending.replace("_", " ") in ex.status.text and f"{ref.end_time:.4f}" in ex.status.text
    assert ex.play_button.label == "play"
    paths = ex.export()
    assert [os.path.basename(p) for p in paths[:2]] == ["dampedra-state.json", "dampedra-solution.json"]
    with open(paths[0]) as f:
        assert state_from_json(f.read()) == ex.game
    with open(paths[1]) as f:
        doc = json.load(f)
    assert state_from_json(doc) == ex.game
    assert doc["solution"] == json.loads(json.dumps(ex.game.solve().to_dict()))
    if len(paths) == 3:
        with open(paths[2], "rb") as f:
            assert f.read(8) == b"\x89PNG\r\n\x1a\n"


def test_cli_errors_are_one_line(tmp_path):
    bad = tmp_path / "bad.json"
    bad.write_text('{"attacker": {"position": [0, 0], "velocity": [0, 0], "max_accel": 1}}')
    for args, msg in (
        (["--state", str(tmp_path / "missing.json")], "no such file"),
        (["--state", str(bad)], "'defender'"),
        (["--case", "1", "--state", str(bad)], "either --case or --state"),
    ):
        r = subprocess.run([sys.executable, "-m", "dampedra", "explore", "--no-browser", *args],
                           capture_output=True, text=True, timeout=60)
        assert r.returncode == 2, r.stderr
        assert msg in r.stderr and "Traceback" not in r.stderr and len(r.stderr.strip().splitlines()) == 1


def test_server_listens_on_loopback_unless_told():
    pytest.importorskip("bokeh")
    from dampedra.explore.app import ExplorerServer

    srv = ExplorerServer(Game.paper_case(1), port=0)
    try:
        bound = [so.getsockname()[0] for so in srv.server._http._sockets.values()]
        assert bound == ["127.0.0.1"] and srv.url == f"http://127.0.0.1:{srv.port}/"
        assert all(o.split(":")[0] in ("127.0.0.1", "localhost") for o in srv.origins)
    finally:
        srv.server.stop()


def test_cli_without_bokeh_names_the_extra():
    code = ("import sys; sys.modules['bokeh'] = None; from dampedra.cli import main; "
            "sys.exit(main(['explore', '--no-browser', '--port', '0']))")
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and "pip install 'dampedra[explore]'" in r.stderr and "Traceback" not in r.stderr


def test_cli_port_in_use_is_one_line():
    import socket

    pytest.importorskip("bokeh")
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        s.listen(1)
        port = s.getsockname()[1]
        r = subprocess.run([sys.executable, "-m", "dampedra", "explore", "--no-browser", "--port", str(port)],
                           capture_output=True, text=True, timeout=60)
    assert r.returncode == 2 and f"cannot listen on 127.0.0.1:{port}" in r.stderr, r.stderr
    assert len(r.stderr.strip().splitlines()) == 1


@pytest.mark.skipif(sys.platform == "win32", reason="SIGINT to a child process")
def test_cli_serves_on_loopback_and_stops_on_ctrl_c():
    import signal
    import urllib.request

    pytest.importorskip("bokeh")
    from interrupting import default_sigint

    p = subprocess.Popen([sys.executable, "-m", "dampedra", "explore", "--no-browser", "--port", "0", "--case", "3"],
                         stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, preexec_fn=default_sigint)
    try:
        line = p.stdout.readline()
        assert line.startswith("dampedra explore: serving http://127.0.0.1:"), line + p.stderr.read()
        url = line.split("serving ")[1].split(" ")[0]
        with urllib.request.urlopen(url, timeout=60) as r:
            assert r.status == 200 and b"bokeh" in r.read().lower()
        p.send_signal(signal.SIGINT)
        out, err = p.communicate(timeout=30)
        assert p.returncode == 0 and "stopped" in out and "Traceback" not in err
    finally:
        if p.poll() is None:
            p.kill()
            p.wait()


# ----------------------------------------------------------------------------- the browser


def _chromium():
    for name in ("chromium", "chromium-browser", "google-chrome"):
        p = shutil.which(name)
        if p:
            return p
    return None


@pytest.fixture(scope="module")
def browser(tmp_path_factory):
    pytest.importorskip("bokeh")
    pytest.importorskip("selenium", reason="the browser tests need selenium (the [test] extra)")
    binary, driver_path = _chromium(), shutil.which("chromedriver")
    if binary is None or driver_path is None:
        pytest.skip("the browser tests need Chromium and chromedriver (apt-get install chromium chromium-driver)")
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service

    from dampedra.explore.app import ExplorerServer

    srv = ExplorerServer.start_in_thread(Game.paper_case(1), port=0, export_dir=str(tmp_path_factory.mktemp("x")))
    opts = webdriver.ChromeOptions()
    for a in ("--headless=new", "--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage", "--window-size=1400,1000"):
        opts.add_argument(a)
    opts.binary_location = binary
    opts.set_capability("goog:loggingPrefs", {"browser": "ALL"})
    try:
        drv = webdriver.Chrome(service=Service(driver_path), options=opts)
    except Exception as exc:  # noqa: BLE001 - any start failure of the browser is a skip
        srv.stop()
        pytest.skip(f"headless Chromium does not start here: {type(exc).__name__}: {exc}")
    drv.set_script_timeout(30)
    drv.get(srv.url)
    assert _wait(lambda: drv.execute_script(
        "return window.Bokeh && Bokeh.documents.length > 0 && Bokeh.documents[0].get_model_by_name('solution')"
        " != null && Bokeh.documents[0].get_model_by_name('solution').text.length > 0"), 60), "the page did not load"
    yield drv, srv
    drv.quit()
    srv.stop()


def _wait(cond, timeout=30.0, every=0.05):
    """Polls ``cond`` until it is truthy (its value) or the timeout (None)."""
    end = time.monotonic() + timeout
    while True:
        v = cond()
        if v:
            return v
        if time.monotonic() > end:
            return None
        time.sleep(every)


def _model_text(drv, name):
    return drv.execute_script(f"return Bokeh.documents[0].get_model_by_name('{name}').text")


def _shown_text(drv, name):
    """The text a Div shows (its rendered element, inside Bokeh's shadow DOM)."""
    return drv.execute_script(
        f"const v = Bokeh.index.find_one(Bokeh.documents[0].get_model_by_name('{name}'));"
        "return v == null ? null : (v.shadow_el || v.el).textContent;")


def _image_digest(drv):
    """Length and a checksum of the region image the page holds."""
    return drv.execute_script("""
        const im = Bokeh.documents[0].get_model_by_name('image_source').data.image[0];
        const a = im.array !== undefined ? im.array : im;
        let h = 0;
        for (let i = 0; i < a.length; i++) { h = (Math.imul(h, 31) + a[i]) | 0; }
        return [a.length, h];
    """)


def _idle(srv, quiet=1.0):
    """Waits until the page shows the fine map and no update came for ``quiet`` seconds."""
    ex = srv.explorers[0]
    end = time.monotonic() + 60
    last, since = ex.updates, time.monotonic()
    while time.monotonic() < end:
        if ex.updates != last:
            last, since = ex.updates, time.monotonic()
        elif ex.resolution == dampedra.explore.FINE_RESOLUTION and time.monotonic() - since >= quiet:
            return True
        time.sleep(0.05)
    return False


def test_browser_loads_without_errors_and_shows_the_regions(browser):
    drv, srv = browser
    assert _idle(srv)
    time.sleep(0.3)
    severe = [e for e in drv.get_log("browser") if e["level"] in ("SEVERE", "ERROR")]
    assert severe == []
    assert "Defender wins" in _shown_text(drv, "solution")
    from PIL import Image
    import io

    img = np.asarray(Image.open(io.BytesIO(drv.get_screenshot_as_png())).convert("RGB")).reshape(-1, 3).astype(int)

    def share(rgba):
        c = np.round(np.array(rgba[:3]) * 255)
        return np.mean(np.all(np.abs(img - c) <= 3, axis=1))

    # case 1: a visible ADR (R_I yellow) and ADR inside the defender's MRR (orange)
    assert share(COLORS["R_I"]) > 0.01
    assert share(COLORS["overlap"]) > 1e-4
    assert np.mean(np.all(img >= 250, axis=1)) < 0.95  # not blank


def _screen_xy(drv, x, y):
    return drv.execute_script("""
        const pv = Bokeh.index.find_one(Bokeh.documents[0].get_model_by_name('map'));
        const r = pv.canvas_view.el.getBoundingClientRect();
        return [r.left + pv.frame.x_scale.compute(arguments[0]), r.top + pv.frame.y_scale.compute(arguments[1])];
    """, x, y)


def _real_drag(drv, sx, sy, dx, dy, steps=8):
    from selenium.webdriver.common.actions.action_builder import ActionBuilder
    from selenium.webdriver.common.actions.mouse_button import MouseButton

    ab = ActionBuilder(drv)
    ab.pointer_action.move_to_location(int(sx), int(sy)).pointer_down(MouseButton.LEFT)
    for k in range(1, steps + 1):
        ab.pointer_action.move_to_location(int(sx + dx * k / steps), int(sy + dy * k / steps))
    ab.pointer_action.pointer_up(MouseButton.LEFT)
    ab.perform()


def test_browser_drag_of_the_attacker_changes_panel_and_map(browser, capsys):
    from dampedra.explore.app import solution_html

    drv, srv = browser
    ex = srv.explorers[0]
    assert _idle(srv)
    before_text, before_labels = _model_text(drv, "solution"), ex.frame.map.labels.copy()
    before_image = _image_digest(drv)
    x0, y0 = ex.game.attacker.position
    sx, sy = _screen_xy(drv, x0, y0)
    # the page's clock: pointer down and up, and every change of the panel's text
    drv.execute_script("""
        window._dd = {changes: [], moves: [], down: null, up: null};
        const m = Bokeh.documents[0].get_model_by_name('solution');
        m.connect(m.properties.text.change, () => window._dd.changes.push(performance.now()));
        document.addEventListener('pointerdown', () => { window._dd.down = performance.now(); }, true);
        document.addEventListener('pointerup', () => { window._dd.up = performance.now(); }, true);
        document.addEventListener('pointermove', () => { window._dd.moves.push(performance.now()); }, true);
    """)
    _real_drag(drv, sx, sy, -96, -48)
    assert _wait(lambda: _model_text(drv, "solution") != before_text, 30), "the panel did not change"
    hx = _wait(lambda: (lambda d: d if d[0] != x0 else None)(drv.execute_script(
        "const d = Bokeh.documents[0].get_model_by_name('players').data; return [d.x[0], d.y[0]]")), 30)
    assert hx is not None and hx[0] < x0 and hx[1] > y0
    assert _idle(srv)
    dd = drv.execute_script("return window._dd")
    assert dd["down"] is not None and dd["up"] is not None and dd["changes"]
    # latency of each panel update behind the pointer event that preceded it
    events = sorted([dd["down"], *dd["moves"], dd["up"]])
    lat = [c - max(e for e in events if e <= c) for c in dd["changes"] if c >= events[0]]
    assert lat
    with capsys.disabled():
        print(f"\n[explore] drag to updated solution panel: median {np.median(lat):.0f} ms, worst {max(lat):.0f} ms "
              f"({len(lat)} panel updates during a {dd['up'] - dd['down']:.0f} ms drag; last one "
              f"{dd['changes'][-1] - dd['up']:.0f} ms after the release)")
    game = ex.game
    assert game.attacker.position == pytest.approx(tuple(hx), abs=1e-12)
    assert game.attacker.velocity == Game.paper_case(1).attacker.velocity
    sol = game.solve()
    assert _wait(lambda: _model_text(drv, "solution") == solution_html(sol, ex.frame), 30)
    assert "%.6f" % sol.value in _shown_text(drv, "solution")
    assert not np.array_equal(ex.frame.map.labels, before_labels)
    assert _wait(lambda: _image_digest(drv) != before_image, 30), "the map on the page did not change"
    want = ex.frame.image.reshape(-1).astype(np.int64)
    h = 0
    for v in want:  # the page's image is the server's fine frame
        h = (h * 31 + int(v)) & 0xFFFFFFFF
    h = h - (1 << 32) if h >= 1 << 31 else h
    assert _wait(lambda: _image_digest(drv) == [len(want), h], 30)


def test_browser_drag_of_a_velocity_tip_sets_the_velocity(browser):
    from dampedra.explore.app import VELOCITY_SCALE

    drv, srv = browser
    ex = srv.explorers[0]
    assert _idle(srv)
    g = ex.game
    assert g.attacker.velocity == (0.0, 0.0)  # case 1: the tip lies under the attacker
    drv.execute_script("""
        const fig = Bokeh.documents[0].get_model_by_name('map');
        fig.toolbar.active_drag = fig.toolbar.tools.find(
            t => t.description != null && t.description.startsWith('drag the tips'));
    """)
    try:
        sx, sy = _screen_xy(drv, *g.attacker.position)
        _real_drag(drv, sx, sy, 60, 0)
        tip = _wait(lambda: (lambda d: d if d[0] != g.attacker.position[0] else None)(drv.execute_script(
            "const d = Bokeh.documents[0].get_model_by_name('tips').data; return [d.x[0], d.y[0]]")), 30)
        assert tip is not None and tip[0] > g.attacker.position[0]
        assert _wait(lambda: ex.game.attacker.velocity != (0.0, 0.0), 30)
        assert ex.game.attacker.position == g.attacker.position
        want = ((tip[0] - g.attacker.position[0]) / VELOCITY_SCALE, (tip[1] - g.attacker.position[1]) / VELOCITY_SCALE)
        assert ex.game.attacker.velocity == pytest.approx(want, abs=1e-9)
        assert ex.game.attacker.velocity[0] > 0.5
    finally:
        drv.execute_script("""
            const fig = Bokeh.documents[0].get_model_by_name('map');
            fig.toolbar.active_drag = fig.toolbar.tools.find(
                t => t.description != null && t.description.startsWith('drag the players'));
        """)


def test_browser_ua_above_ud_shows_the_message_and_keeps_the_picture(browser):
    drv, srv = browser
    ex = srv.explorers[0]
    assert _idle(srv)
    text, image, game = _model_text(drv, "solution"), ex.img_src.data["image"][0], ex.game
    shown = _image_digest(drv)
    drv.execute_script("Bokeh.documents[0].get_model_by_name('ua').value = 2.6")
    assert _wait(lambda: "must be below u_D" in (_shown_text(drv, "message") or ""), 30)
    time.sleep(0.5)
    assert _model_text(drv, "solution") == text
    assert ex.img_src.data["image"][0] is image and ex.game == game
    assert _image_digest(drv) == shown
    drv.execute_script("Bokeh.documents[0].get_model_by_name('ua').value = 1.0")
    assert _wait(lambda: _model_text(drv, "message") == "", 30)


def test_browser_play_advances_the_animation(browser):
    drv, srv = browser
    assert _idle(srv)
    drv.execute_script("""
        const v = Bokeh.index.find_one(Bokeh.documents[0].get_model_by_name('play'));
        (v.shadow_el || v.el).querySelector('button').click();
    """)

    def frame():
        t = _shown_text(drv, "status") or ""
        if "frame " not in t:
            return None
        return int(t.split("frame ")[1].split(" ")[0])

    k1 = _wait(frame, 30)
    assert k1 is not None, "the play did not start"
    k2 = _wait(lambda: (frame() or 0) > k1 and frame(), 30)
    assert k2 is not None and k2 > k1
    played = _wait(lambda: drv.execute_script(
        "return Bokeh.documents[0].get_model_by_name('play').label") == "play", 60)
    assert played and "at t = " in _shown_text(drv, "status")
    severe = [e for e in drv.get_log("browser") if e["level"] in ("SEVERE", "ERROR")]
    assert severe == []


# ----------------------------------------------------------------------------- legend and export


def test_legend_lies_outside_the_map_and_names_both_players(tmp_path):
    from dampedra.explore.app import ATTACKER_COLOR, DEFENDER_COLOR

    ex = _explorer(tmp_path)
    from bokeh.models import Legend

    legends = list(ex.fig.select({"type": Legend}))
    assert len(legends) == 1
    legend = legends[0]
    # a side panel of the figure, not an annotation over its frame
    assert legend not in ex.fig.center and any(legend in side for side in (ex.fig.below, ex.fig.right, ex.fig.left,
                                                                           ex.fig.above))
    labels = [it.label.value for it in legend.items]
    assert len(labels) == len(set(labels))
    for who, color, row in (("attacker", ATTACKER_COLOR, 0), ("defender", DEFENDER_COLOR, 1)):
        mine = [it for it in legend.items if it.label.value.startswith(who)]
        assert len(mine) >= 3, (who, labels)  # the player, its velocity tip and its isochrone
        for it in mine:
            # an entry of a renderer that draws both players shows its own player's row
            assert it.index == row, it.label.value
            data = it.renderers[0].data_source.data
            assert data["color"][row] == color, (it.label.value, data["color"])
    assert any("isochrone" in lab and lab.startswith("attacker") for lab in labels)
    # each colour of the region image has its swatch
    from dampedra.plot import COLORS

    swatches = {it.renderers[0].glyph.fill_color for it in legend.items
                if getattr(it.renderers[0].glyph, "marker", None) == "square"}
    want = {"#%02x%02x%02x" % tuple(int(round(255 * c)) for c in rgba[:3]) for rgba in COLORS.values()}
    assert swatches == want
    # the swatches draw nothing on the map
    for it in legend.items:
        if getattr(it.renderers[0].glyph, "marker", None) == "square":
            assert all(np.isnan(v) for v in it.renderers[0].data_source.data["x"])


def test_the_explore_extra_installs_what_export_needs(tmp_path):
    tomllib = pytest.importorskip("tomllib", reason="reading pyproject.toml needs Python 3.11")
    from pathlib import Path

    pyproject = tomllib.loads((Path(__file__).resolve().parent.parent / "pyproject.toml").read_text())
    names = {r.split(">")[0].split("=")[0].split("[")[0].strip() for r in
             pyproject["project"]["optional-dependencies"]["explore"]}
    assert {"bokeh", "matplotlib"} <= names
    pytest.importorskip("matplotlib")
    paths = _explorer(tmp_path).export()
    assert [os.path.basename(p) for p in paths] == ["dampedra-state.json", "dampedra-solution.json",
                                                     "dampedra-map.png"]
    with open(paths[2], "rb") as f:
        assert f.read(8) == b"\x89PNG\r\n\x1a\n"


def test_browser_legend_box_does_not_cover_the_map(browser):
    drv, srv = browser
    boxes = drv.execute_script("""
        const doc = Bokeh.documents[0];
        const fv = Bokeh.index.find_one(doc.get_model_by_name('map'));
        const lv = Bokeh.index.find_one(doc.get_model_by_name('legend'));
        return [fv.frame.bbox, lv.bbox];
    """)
    frame, legend = boxes
    assert legend["x1"] > legend["x0"] and legend["y1"] > legend["y0"]
    apart = (legend["x0"] >= frame["x1"] or legend["x1"] <= frame["x0"] or legend["y0"] >= frame["y1"]
             or legend["y1"] <= frame["y0"])
    assert apart, boxes
