"""The front explorer page and the decision-support picks on Front.

Picks are checked on hand-made fronts (known answers) and against brute force / the report's own
picks on random fronts; the page is checked in a real headless chromium (see the browser section).
"""
from __future__ import annotations

import numpy as np
import pytest

from milpdesign.model.front import Front, FrontPoint, TypeDesign
from milpdesign.model.objectives import OBJECTIVES, nondominated_mask


def _point(cost, energy, time, planner="AGD", n_ground=1):
    types = {"aerial_m": TypeDesign(0), "aerial_l": TypeDesign(0),
             "ground": TypeDesign(n_ground, "V1", "LiPo", energy / max(n_ground, 1))}
    return FrontPoint(float(cost), float(energy), float(time), planner, types)


def _front(rows):
    return Front(OBJECTIVES, [_point(*r) for r in rows])


# cost, energy, time: a convex time-cost trade-off whose knee is (1, ., 3)
HAND = [(0, 50, 10), (1, 60, 3), (4, 40, 2), (10, 90, 0), (2, 30, 3.5)]


def _random_front(seed, n=40):
    rng = np.random.default_rng(seed)
    values = rng.uniform(0, 100, size=(n, 3))
    values = values[nondominated_mask(values)]
    return Front(OBJECTIVES, [_point(c, e, t, planner=("AGD", "DARP", "MRTA")[i % 3])
                              for i, (c, e, t) in enumerate(values)])


def test_knee_of_a_hand_made_front():
    front = _front(HAND)
    # z = (cost/10, time/10): 1 - z sums are 0, 0.6, 0.4, 0, 0.45 -> (1, 60, 3)
    assert front.knee().objectives() == (1, 60, 3)
    # in (cost, energy, time), z sums over cost/10, (e-30)/60, time/10: (2, 30, 3.5) scores 1 - 0.55 = 0.45 best
    assert front.knee(("cost_usd", "energy_wh", "time_s")).objectives() == (2, 30, 3.5)


def test_budget_picks_on_a_hand_made_front():
    front = _front(HAND)
    assert front.cheapest().objectives() == (0, 50, 10)
    assert front.cheapest(max_time_s=3).objectives() == (1, 60, 3)
    assert front.cheapest(max_time_s=3, max_energy_wh=50).objectives() == (4, 40, 2)
    assert front.fastest(max_cost_usd=5).objectives() == (4, 40, 2)
    assert front.lowest_energy(max_time_s=2.5).objectives() == (4, 40, 2)
    assert front.cheapest(max_time_s=-1) is None
    assert {k: p.objectives() for k, p in front.extremes().items()} == {
        "cost_usd": (0, 50, 10), "energy_wh": (2, 30, 3.5), "time_s": (10, 90, 0)}
    sub = front.filter(max_cost_usd=4, max_time_s=None)
    assert isinstance(sub, Front) and [p.cost_usd for p in sub.points] == [0, 1, 2, 4]
    with pytest.raises(ValueError, match="max_speed"):
        front.filter(max_speed=3)


@pytest.mark.parametrize("seed", range(6))
def test_budget_picks_match_brute_force(seed):
    front = _random_front(seed)
    rng = np.random.default_rng(100 + seed)
    for _ in range(20):
        budgets = dict(zip(("max_cost_usd", "max_energy_wh", "max_time_s"), rng.uniform(10, 100, 3)))
        inside = [p for p in front.points if p.cost_usd <= budgets["max_cost_usd"]
                  and p.energy_wh <= budgets["max_energy_wh"] and p.time_s <= budgets["max_time_s"]]
        assert front.filter(**budgets).points == sorted(inside, key=lambda p: p.objectives())
        for name, objective in (("cheapest", "cost_usd"), ("fastest", "time_s"), ("lowest_energy", "energy_wh")):
            got = getattr(front, name)(**budgets)
            if not inside:
                assert got is None
            else:
                assert getattr(got, objective) == min(getattr(p, objective) for p in inside)


# --- the page's data ----------------------------------------------------------------------------
import json  # noqa: E402
import shutil  # noqa: E402
from pathlib import Path  # noqa: E402

from milpdesign.api import explore  # noqa: E402
from milpdesign.model.catalog import load_catalog  # noqa: E402
from milpdesign.model.study import load_study  # noqa: E402
from milpdesign.report.explore import explorer_data, script_json  # noqa: E402
from milpdesign.tables.store_access import simulate_study  # noqa: E402

MINI = "tests/data/mini.toml"
CATALOG = load_catalog()
EVIL_TITLE = "<img src=x onerror=alert(1)>"


def test_script_json_cannot_leave_its_element():
    value = {"title": "</script><script>alert(1)</script><!-- & \u2028", "n": [1.5, 2]}
    text = script_json(value)
    assert not any(c in text for c in "<>&\u2028") and json.loads(text) == value


def test_page_data_per_robot_breakdowns_add_up():
    from milpdesign.model.front import evaluate_design
    designs = [{"aerial_m": TypeDesign(2, "V1", "", 80.0), "ground": TypeDesign(1, "V2", "", 300.0)},
               {"aerial_l": TypeDesign(1, "V2", "", 150.0)}, {"ground": TypeDesign(3, "V1", "", 40.0)}]
    points = []
    for i, types in enumerate(designs):
        sized = {t: TypeDesign(0) for t in ("aerial_m", "aerial_l", "ground")}
        for t, d in types.items():  # the least-cost battery of the resource model
            from milpdesign.model.resources import design_robot
            sized[t] = TypeDesign(d.count, d.actuation, design_robot(CATALOG, t, d.actuation, d.capacity_wh).battery,
                                  d.capacity_wh)
        points.append(evaluate_design(CATALOG, "DARP", sized, 100.0 * (3 - i)))
    front = Front(OBJECTIVES, points)
    data = explorer_data("t", "s", front, CATALOG, {"other": Front(OBJECTIVES, points[:2])})
    assert len(data["points"]) == 3 and len(data["layers"][0]["points"]) == 2
    for p, rec in zip(front.points, data["points"]):
        assert sum(r["count"] * r["cost_usd"] for r in rec["robots"]) == pytest.approx(p.cost_usd, rel=1e-9)
        assert sum(r["count"] * r["capacity_wh"] for r in rec["robots"]) == pytest.approx(p.energy_wh, rel=1e-9)
        assert rec["margin_kg"] == min(r["m_max_kg"] - r["mass_kg"] for r in rec["robots"]) and rec["margin_kg"] > 0
        assert rec["fleet"] == p.fleet_label and rec["types"] == [t for t, d in p.types.items() if d.count]
    roles = {r: data["points"][k["index"]] for k in data["picks"] for r in [k["role"]]}
    assert roles["knee"]["cost_usd"] == front.knee().cost_usd
    assert roles["lowest energy"]["energy_wh"] == front.lowest_energy().energy_wh
    for steps in data["steps"]:
        assert nondominated_mask(steps).all() and steps == sorted(steps)


# --- the page in a real headless browser ----------------------------------------------------
CHROMIUM = shutil.which("chromium") or "/usr/bin/chromium"
CHROMIUM_ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                 "--disable-background-networking", "--disable-component-update", "--disable-sync"]


@pytest.fixture(scope="module")
def pages(tmp_path_factory):
    """The mini study simulated once; its explorer page, and one for a study with a hostile title."""
    root = tmp_path_factory.mktemp("explore")
    study = load_study(MINI)
    simulate_study(study, CATALOG, cache_dir=root / "cache", workers=2, progress=False)
    page = explore(study, CATALOG, cache=root / "cache", out=root / "mini.html")
    evil_toml = root / "evil.toml"
    evil_toml.write_text(Path(MINI).read_text().replace(
        'title = "Mini study (end-to-end test)"', f'title = "{EVIL_TITLE}"').replace(
        'name = "ground only"', 'name = "</script><script>window.__pwned = 1</script>"'))
    evil = explore(load_study(evil_toml), CATALOG, cache=root / "cache", out=root / "evil.html")
    shared = [explore(study, CATALOG, cache=root / "cache", task=t, out=root / "shared" / f"{t}.html",
                      plotly_js=root / "plotly.min.js") for t in ("1", "2")]
    return root, study, page, evil, shared


@pytest.fixture(scope="module")
def browser():
    if not Path(CHROMIUM).exists():
        pytest.skip("chromium is not installed (apt-get install chromium; .ci/run installs it)")
    sync_api = pytest.importorskip("playwright.sync_api", reason="playwright is not installed (the [test] extra)")
    with sync_api.sync_playwright() as pw:
        b = pw.chromium.launch(executable_path=CHROMIUM, args=CHROMIUM_ARGS)
        yield b
        b.close()


def _open(browser, path):
    """Load ``path`` offline; return (page, problems) where problems collects console errors, page
    errors, dialogs (alert) and any request that is not a local file."""
    page = browser.new_page(viewport={"width": 1400, "height": 1100})
    problems = []
    page.on("console", lambda m: m.type == "error" and problems.append(f"console: {m.text}"))
    page.on("pageerror", lambda e: problems.append(f"pageerror: {e}"))
    page.on("dialog", lambda d: (problems.append(f"dialog: {d.message}"), d.dismiss()))
    page.on("request", lambda r: r.url.startswith("file://") or r.url.startswith(("data:", "blob:"))
            or problems.append(f"request: {r.url}"))
    page.goto(Path(path).resolve().as_uri())
    page.wait_for_selector("body[data-ready='1']", timeout=30_000)
    return page, problems


@pytest.fixture(scope="module")
def main_page(pages, browser):
    """The mini study's page, loaded once (about 5 s on a busy 2-core machine) for the tests below."""
    page, problems = _open(browser, pages[2])
    yield page, problems
    page.close()


def _table(study, cache, task="1"):
    from simulation.store import ResultStore

    from milpdesign.tables.design_table import build_design_table
    with ResultStore.open(cache) as store:
        return build_design_table(study, study.tasks[int(task) - 1], CATALOG, store)


def _front_of(study, cache, task="1", constraints=None):
    from milpdesign.model.problem import DesignProblem
    from milpdesign.solvers import solve
    return solve(DesignProblem(_table(study, cache, task), CATALOG, constraints or study.constraints), "antichain")


MARKERS = "document.querySelectorAll('#plot{j} .scatterlayer .trace')[1].querySelectorAll('path.point').length"


def test_page_loads_offline_and_draws_every_design(pages, main_page):
    root, study, _, _, _ = pages
    front = _front_of(study, root / "cache")
    page, problems = main_page
    n = len(front.points)
    assert page.evaluate("explorer.points") == n
    for j in range(3):
        assert page.evaluate(MARKERS.format(j=j)) == n
    assert page.evaluate("document.getElementById('plot3d').data[0].x.length") == n
    assert page.evaluate("document.querySelectorAll('#plot3d canvas').length") >= 1
    assert page.evaluate("document.querySelectorAll('#table tbody tr').length") == n
    assert page.evaluate("document.querySelectorAll('#layers input').length") == 2 + 2  # comparisons + other tasks
    assert problems == []


def test_filters_change_the_highlighted_set(pages, main_page):
    root, study, _, _, _ = pages
    front = _front_of(study, root / "cache")
    page, problems = main_page
    everyone = list(range(len(front.points)))
    assert page.evaluate("explorer.highlighted()") == everyone
    time_s = float(np.median([p.time_s for p in front.points]))
    page.evaluate(f"explorer.setBudget('time_s', {time_s})")
    inside = [i for i, p in enumerate(front.points) if p.time_s <= time_s]
    assert 0 < len(inside) < len(everyone) and page.evaluate("explorer.highlighted()") == inside
    dim = "document.getElementById('plot0').data[1].marker.color.filter(c => c.startsWith('rgba(150')).length"
    assert page.evaluate(dim) == len(everyone) - len(inside)
    assert page.evaluate("document.querySelectorAll('#table tbody tr').length") == len(inside)
    assert page.evaluate("explorer.csv().trim().split('\\n').length") == len(inside) + 1
    # a cell a spreadsheet would evaluate as a formula stays text; numbers, even negative, stay numbers
    cells = page.evaluate("['=1+2', '+x', '@SUM(A1)', '-cmd', 'a,b', 'AGD', -1.5].map(explorer.csvCell)")
    assert cells == ["'=1+2", "'+x", "'@SUM(A1)", "'-cmd", '"a,b"', "AGD", "-1.5"]
    planner = front.points[inside[0]].planner
    page.click(f"#planner-{list(dict.fromkeys(p.planner for p in front.points)).index(planner)}")
    assert page.evaluate("explorer.highlighted()") == [i for i in inside if front.points[i].planner != planner]
    page.click("#reset")
    assert page.evaluate("explorer.highlighted()") == everyone
    page.click("th[data-key=time_s]")  # sort the table by time
    times = page.evaluate("[...document.querySelectorAll('#table tbody tr')].map(r => r.cells[6].textContent)")
    assert [float(t.replace(",", "")) for t in times] == sorted(round(p.time_s, 1) for p in front.points)
    assert problems == []


def test_hostile_names_are_shown_as_text_and_run_nothing(pages, browser):
    _, _, _, evil, _ = pages
    page, problems = _open(browser, evil)
    assert page.evaluate("document.getElementById('title').textContent") == EVIL_TITLE
    assert page.evaluate("document.title").startswith(EVIL_TITLE)
    assert page.evaluate("document.querySelectorAll('img').length") == 0
    assert page.evaluate("window.__pwned") is None
    layer = page.evaluate("[...document.querySelectorAll('#layers label')].map(l => l.textContent)")
    assert any(s.startswith("</script><script>window.__pwned = 1</script>") for s in layer)
    assert problems == []
    page.close()


def test_pages_can_share_one_plotly_file(pages, browser):
    root, _, _, _, shared = pages
    assert (root / "plotly.min.js").stat().st_size > 1_000_000
    assert all(path.stat().st_size < 200_000 for path in shared)  # the library is not inlined
    page, problems = _open(browser, shared[1])  # loads ../plotly.min.js through the page's CSP
    assert page.evaluate("explorer.points") > 0 and problems == []
    page.close()


def _page_data(path):
    text = Path(path).read_text()
    start = text.index('<script id="explorer-data" type="application/json">') + len(
        '<script id="explorer-data" type="application/json">')
    return json.loads(text[start:text.index("</script>", start)])


def test_report_page_from_study_result_matches_explore(pages, tmp_path):
    from types import SimpleNamespace

    from milpdesign.report.explore import write_study_explorer
    root, study, path, _, _ = pages
    fronts = {t.name: _front_of(study, root / "cache", str(i)) for i, t in enumerate(study.tasks, start=1)}
    comparisons = {c.name: _front_of(study, root / "cache", "1", c.constraints) for c in study.comparisons}
    result = SimpleNamespace(study=study, fronts=fronts, comparisons=comparisons)
    mine = _page_data(write_study_explorer(result, CATALOG, tmp_path / "explore.html"))
    theirs = _page_data(path)
    for key in ("title", "subtitle", "points", "steps", "picks", "layers"):
        assert mine[key] == theirs[key], key
    assert [layer["name"] for layer in mine["layers"]] == [*comparisons, *(f"task: {t.name}" for t in study.tasks[1:])]


def test_page_uses_the_palettes_planner_colours_and_mix_markers(pages, main_page):
    """The explorer's 2-D traces carry the same colour per planner and marker per fleet mix as the
    PNG figures (both read milpdesign.report.palette)."""
    from milpdesign.report.palette import mix_markers, planner_colours

    root, study, _, _, _ = pages
    front = _front_of(study, root / "cache")
    page, _ = main_page
    trace = page.evaluate("(() => { const t = document.getElementById('plot0').data[1];"
                          " return {colour: t.marker.color, symbol: t.marker.symbol}; })()")
    colours = planner_colours(sorted({p.planner for p in front.points}))
    markers = mix_markers((tuple(t for t, d in p.types.items() if d.count) for p in front.points), scatter3d=True)
    assert trace["colour"] == [colours[p.planner] for p in front.points]
    assert trace["symbol"] == [markers[tuple(t for t, d in p.types.items() if d.count)].plotly for p in front.points]


# the symbols plotly's 3-D scatter draws legibly (its 'x' is an emoji: an empty box in headless chromium)
SCATTER3D_SYMBOLS = {"circle", "circle-open", "square", "square-open", "diamond", "diamond-open", "cross"}
# per legend entry of the 3-D view: its text and the symbol its marker is drawn with (plotly's
# legend draws each trace's marker as an SVG path whose class names the trace)
LEGEND = """[...document.querySelectorAll('#plot3d .legend .traces')].map(e => {
  const t = e.__data__[0].trace; return [e.querySelector('.legendtext').textContent, t.marker.symbol,
  e.querySelector('.legendpoints path') !== null]; })"""


@pytest.fixture(scope="module")
def every_mix_page(pages, browser):
    """A page whose front has every paper fleet mix, three planners and the longest fleets and
    battery lists (three types, several robots): what could push the table out of its card."""
    from milpdesign.model.front import evaluate_design
    from milpdesign.model.resources import design_robot
    from milpdesign.report.explore import write_explorer
    from milpdesign.report.palette import PAPER_MIXES
    root = pages[0]
    points = []
    for i, (mix, planner) in enumerate(zip(PAPER_MIXES * 2, ["AGD", "DARP-W", "AGD-W"] * 5, strict=False)):
        types = {}
        for t in CATALOG.robot_types:
            n = (i % 3) + 1 if t in mix else 0
            energy = 40.0 + 7 * i
            battery = design_robot(CATALOG, t, "V2", energy).battery if n else ""
            types[t] = TypeDesign(n, "V2", battery, energy) if n else TypeDesign(0)
        points.append(evaluate_design(CATALOG, planner, types, 3000.0 - 100 * i))
    front = Front(OBJECTIVES, points)
    path = write_explorer(explorer_data("every mix", "s", front, CATALOG), root / "mixes" / "mixes.html",
                          plotly_js=root / "plotly.min.js")
    page, problems = _open(browser, path)
    yield front, page, problems
    page.close()


def test_3d_view_draws_the_2d_markers_and_a_legend_of_them(every_mix_page):
    from milpdesign.report.figures import fleet_mix
    from milpdesign.report.palette import PAPER_MIXES
    front, page, problems = every_mix_page
    symbols_3d = page.evaluate("document.getElementById('plot3d').data[0].marker.symbol")
    mixes = [" + ".join(fleet_mix(p)) for p in front.points]
    for j in range(3):
        assert page.evaluate(f"document.getElementById('plot{j}').data[1].marker.symbol") == symbols_3d
    assert set(symbols_3d) <= SCATTER3D_SYMBOLS
    per_mix = dict(zip(mixes, symbols_3d, strict=True))
    assert len(set(per_mix.values())) == len(per_mix) == 7  # one symbol per mix, none shared
    legend = page.evaluate(LEGEND)
    planners = list(dict.fromkeys(p.planner for p in front.points))
    paper_order = [" + ".join(m) for m in PAPER_MIXES]
    assert [text for text, _, _ in legend] == planners + paper_order
    assert all(drawn for _, _, drawn in legend)
    assert [symbol for _, symbol, _ in legend[len(planners):]] == [per_mix[m] for m in paper_order]
    assert page.evaluate("getComputedStyle(document.querySelector('#plot3d .legend')).display") != "none"
    assert problems == []


def test_design_table_fits_its_card(every_mix_page):
    _, page, problems = every_mix_page
    widths = page.evaluate("""(() => { const c = document.querySelector('.tablecard'),
        t = document.getElementById('table'), w = document.querySelector('.tablewrap');
        return {card: c.clientWidth, card_scroll: c.scrollWidth, table: t.scrollWidth, wrap: w.clientWidth,
                right: t.getBoundingClientRect().right, card_right: c.getBoundingClientRect().right}; })()""")
    assert widths["table"] <= widths["wrap"] <= widths["card"], widths
    assert widths["card_scroll"] <= widths["card"] and widths["right"] <= widths["card_right"], widths
    assert problems == []
