"""The static and interactive reports: rounding, units, targets first, small runs, no network."""

from __future__ import annotations

import json
import re
import sys
import types
from pathlib import Path

import numpy as np
import pytest

from motorbase.errors import ParameterError
from motorbase.report import load_results, render_report
from motorbase.report._format import format_number, header, metrics_html, split_unit
from motorbase.scenarios import (
    SCENARIOS,
    ScenarioResult,
    Target,
    evaluate_targets,
    get_scenario,
    run_scenario,
)

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"
# references to documents a reader of the report does not have
INTERNAL_REFS = re.compile(r"D2\.2\.1|spec §|spec \d|\[DES\]|\[MEM|design notes|seed report|seed §")


@pytest.mark.parametrize("value, text", [
    (0.020000000000000018, "0.02"), (155.37698, "155"), (0.004529314, "0.00453"),
    (98890, "98,890"), (98890.0, "98,890"), (4.440892098500626e-15, "4.44e-15"), (1e-9, "1e-9"),
    (-12.499999281832444, "-12.5"), (True, "yes"), (0.0, "0"), (1234567.8, "1.23e6"),
])
def test_numbers_are_rounded_to_three_significant_digits(value, text):
    assert format_number(value) == text


def test_rounding_keeps_three_significant_digits_on_random_values():
    rng = np.random.default_rng(0)
    for v in rng.lognormal(0.0, 4.0, 500) * rng.choice([-1, 1], 500):
        assert float(format_number(v).replace(",", "")) == pytest.approx(float(f"{v:.3g}"))


@pytest.mark.parametrize("key, label, unit", [
    ("rmse_mm_mean", "rmse mean", "mm"), ("n_shapes", "n shapes", ""),
    ("peak_spring_force_n", "peak spring force", "N"), ("k_n_per_m", "k", "N/m"),
    ("latency_us_p99", "latency p99", "µs"), ("force_reduction_pct", "force reduction", "%"),
    ("stability_max_real_part_per_s", "stability max real part", "1/s"),
    ("peak_jerk_demo_m_s3", "peak jerk demo", "m/s³"), ("onset_error_s", "onset error", "s"),
])
def test_units_are_read_from_metric_names(key, label, unit):
    assert split_unit(key) == (label, unit)
    assert header(key) == (f"{label} ({unit})" if unit else label)


def test_per_item_metrics_become_sortable_tables_with_units_in_headers():
    metrics = {"rmse_mm_mean": 0.0045293, "per_clip": [
        {"name": "a", "onset_error_s": 0.020000000000000018, "final_hand_error_m": 0.05},
        {"name": "b", "onset_error_s": 0.07, "final_hand_error_m": 0.0123456}],
        "rmse_mm": {"Angle": 0.0044, "Sine": 0.0037}}
    text = metrics_html(metrics)
    visible = re.sub(r'data-v="[^"]*"', "", text)
    assert ">0.02<" in visible and "0.020000000000000018" not in visible
    assert "<th>onset error (s)</th>" in text and "<th>final hand error (m)</th>" in text
    assert text.count('class="sortable') == 3 and text.count("<details") == 2
    assert 'data-v="0.0123456"' in text and ">0.0123<" in text       # exact sort key, rounded text
    assert "{'name'" not in text                                      # no Python repr


def _result(tmp_path: Path, small: bool = False) -> ScenarioResult:
    fig = tmp_path / "s" / "a.png"
    fig.parent.mkdir(exist_ok=True)
    fig.write_bytes(PNG_MAGIC)
    targets = [Target("err_mm", "<=", 1.0, "Ijspeert et al. 2013, Fig. 4", "error"),
               Target("n_items", ">=", 30, "issue 16", "size", small=False)]
    metrics = {"err_mm": 2.5, "n_items": 3}
    return ScenarioResult(metrics, {"a": fig}, name="s", small=small,
                          targets=tuple(evaluate_targets(targets, metrics, small=small)))


def test_targets_come_first_and_a_failed_target_is_flagged(tmp_path):
    text = render_report([_result(tmp_path)], tmp_path)
    section = text[text.index('<section id="s">'):]
    assert section.index("<h3>Targets</h3>") < section.index("<figure")
    assert section.index("<figure") < section.index("All metrics")
    assert "0 of 2 met" in section and section.count('class="target failed"') == 2
    assert "2.5 mm" in section and "&lt;= 1 mm" in section
    assert "Ijspeert et al. 2013, Fig. 4" in section
    assert "small run" not in text.lower()


def test_small_run_says_so_and_reports_its_sizes(tmp_path):
    text = render_report([_result(tmp_path, small=True)], tmp_path)
    assert "Small run" in text and "n_items = 3" in text
    assert text.count('class="target ') == 1                 # the full-size target is left out


def test_load_results_reads_a_run_folder_back(tmp_path):
    module = _fake_module(passing=False)
    result = run_scenario("fake_report_scenario", tmp_path)
    (loaded,) = load_results(tmp_path)
    assert loaded.name == result.name and loaded.metrics == json.loads(
        json.dumps(result.metrics))
    assert [o.to_dict() for o in loaded.targets] == [o.to_dict() for o in result.targets]
    assert loaded.series == result.series and set(loaded.figures) == {"line"}
    with pytest.raises(ParameterError, match="no scenario runs here"):
        load_results(tmp_path / "empty")
    del module


# ------------------------------------------------------- a scenario with a failing target
def _fake_module(passing: bool) -> types.ModuleType:
    module = types.ModuleType("motorbase_fake_report_scenario")
    module.DEFAULT_CONFIG = {"value": 1.0}
    module.SMALL_CONFIG = {"value": 1.0}
    module.TITLE = "A fake scenario for the report tests"
    module.ABOUT = "Reproduces nothing; it checks the report."
    module.CAPTIONS = {"line": "A straight line, y (m) over x (m)."}
    module.TARGETS = [Target("value_m", "<=", 2.0 if passing else 0.5, "issue 16", "value")]

    def run(config, out_dir, progress=None):
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt

        fig, ax = plt.subplots(figsize=(3, 2))
        ax.plot([0, 1], [0, config["value"]])
        ax.set(xlabel="x (m)", ylabel="y (m)")
        path = Path(out_dir) / "line.png"
        fig.savefig(path)
        plt.close(fig)
        series = {"line": {"title": "line", "xlabel": "x (m)", "ylabel": "y (m)",
                           "traces": [{"name": "y", "x": [0, 1], "y": [0, config["value"]]}]}}
        return ScenarioResult({"value_m": config["value"], "per_step_mm": [1.0, 0.5, 0.25]},
                              {"line": path}, series=series)

    module.run = run
    sys.modules[module.__name__] = module
    SCENARIOS["fake_report_scenario"] = module.__name__
    return module


@pytest.fixture
def fake_only(monkeypatch):
    saved = dict(SCENARIOS)
    yield lambda passing: _fake_module(passing)
    SCENARIOS.clear()
    SCENARIOS.update(saved)


@pytest.fixture(autouse=True)
def _restore_registry():
    saved = dict(SCENARIOS)
    yield
    SCENARIOS.clear()
    SCENARIOS.update(saved)
    sys.modules.pop("motorbase_fake_report_scenario", None)


@pytest.mark.parametrize("passing, code", [(True, 0), (False, 3)])
def test_demo_prints_the_targets_and_exits_3_when_one_is_missed(tmp_path, passing, code):
    typer_testing = pytest.importorskip("typer.testing")
    from motorbase.cli import EXIT_TARGET_FAILED, app

    _fake_module(passing)
    for name in list(SCENARIOS):
        if name != "fake_report_scenario":
            del SCENARIOS[name]
    result = typer_testing.CliRunner().invoke(app, ["demo", "--out", str(tmp_path), "--small"])
    assert result.exit_code == code, result.output
    assert "targets" in result.output and "value_m" in result.output
    assert ("NO" in result.output) is (not passing)
    if not passing:
        assert code == EXIT_TARGET_FAILED
    assert (tmp_path / "report.html").is_file()
    report = (tmp_path / "report.html").read_text()
    assert "A straight line, y (m) over x (m)." in report and "Reproduces nothing" in report


def test_interactive_report_is_one_file_without_network(tmp_path):
    pytest.importorskip("plotly")
    from motorbase.report import write_interactive_report

    _fake_module(True)
    result = run_scenario("fake_report_scenario", tmp_path)
    path = write_interactive_report([result], tmp_path)
    from plotly.offline import get_plotlyjs

    text = path.read_text()
    assert get_plotlyjs() in text                                       # plotly.js inlined
    ours = text.replace(get_plotlyjs(), "")
    assert len(re.findall(r"<script[^>]*\bsrc=", ours)) == 0          # nothing loaded from outside
    assert not re.search(r"""(src|href)=["']?(https?:)?//""", ours)
    assert "Plotly.newPlot" in text and text.count('class="plot-data"') == 2   # series + curve
    assert 'data-metric="value_m"' in text


def test_scenario_texts_cite_papers_not_internal_documents():
    for name in ("lasa", "periodic", "coupled_agents", "ilc", "discovery", "handover"):
        module = get_scenario(name)
        texts = [module.TITLE, module.ABOUT, *module.CAPTIONS.values(),
                 *(t.source + t.description for t in module.TARGETS), module.__doc__ or ""]
        for text in texts:
            assert not INTERNAL_REFS.search(text), (name, text)
        assert module.TARGETS and all(t.source for t in module.TARGETS)
