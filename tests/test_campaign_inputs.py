"""A campaign refuses bad specs and --out problems before anything is planned, sets a
damaged row aside on resume and flies it again, and its console table and plots read right."""

from __future__ import annotations

import stat

import pytest
from rich.console import Console

from noeflight.campaign import report
from noeflight.campaign.rows import CORRUPT_SUFFIX, RESULTS_FILE, ROWS_DIR
from noeflight.campaign.runner import run_campaign
from noeflight.campaign.spec import MAX_FLIGHTS, load_spec
from noeflight.scenario.errors import ScenarioError
from noeflight.testing import StandInFlight, standin_base_seed

SPEC = """\
base = "fig6"
flights_per_case = 2
[sweep]
"guidance.law" = ["paper", "contour-only", "vfh"]
"""


def run(spec, out, **kw):
    kw.setdefault("flight_fn", StandInFlight())
    kw.setdefault("resolver", standin_base_seed)
    kw.setdefault("progress", "off")
    kw.setdefault("workers", 1)
    return run_campaign(spec, out, **kw)


def refusal(path):
    with pytest.raises(ScenarioError) as err:
        load_spec(path)
    return err.value.problems


def test_a_billion_flights_per_case_is_refused_at_once(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('base = "fig6"\nflights_per_case = 1000000000\n')
    assert refusal(p) == ["s.toml: flights_per_case: 1000000000 is more than the 10000 allowed"]


def test_a_sweep_of_a_hundred_million_cases_is_refused_before_planning(tmp_path):
    p = tmp_path / "s.toml"
    a = ", ".join(str(10 + i / 1000) for i in range(10_000))
    p.write_text(
        f'base = "fig6"\n[sweep]\n"flight.speed_kt" = [{a}]\n"flight.clearance_ft" = [{a}]\n'
    )
    (line,) = refusal(p)
    assert line == (
        "s.toml: sweep: 100000000 cases (10000 x 10000 values) x 1 flights_per_case = "
        f"100000000 flights, more than the {MAX_FLIGHTS} a campaign may plan"
    )


@pytest.mark.parametrize(
    ("content", "words"),
    [
        (b"\xff\xfe base", "s.toml: not UTF-8 text (byte 0)"),
        (b"seed = " + b"9" * 5000, "s.toml: not valid TOML: an integer with too many digits"),
        (b"x = " + b"[" * 2000 + b"]" * 2000, "s.toml: not valid TOML: arrays or tables nested"),
        (b'\xef\xbb\xbfbase = "fig6"\nbogus = 1\n', "s.toml: bogus: unknown key"),  # BOM read
    ],
)
def test_spec_text_problems_are_one_clean_line(tmp_path, content, words):
    p = tmp_path / "s.toml"
    p.write_bytes(content)
    (line,) = refusal(p)
    assert line.startswith(words), line


def test_a_spec_path_that_is_a_folder_is_refused(tmp_path):
    assert refusal(tmp_path) == [f"{tmp_path}: not a file (a campaign spec is a TOML file)"]


def test_out_naming_a_file_is_refused_and_the_file_kept(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(SPEC)
    f = tmp_path / "results"
    f.write_text("keep me")
    with pytest.raises(ScenarioError) as err:
        run(p, f)
    assert err.value.problems == [f"--out: {f} is a file, not a folder"]
    assert f.read_text() == "keep me"


def test_a_corrupt_row_is_set_aside_named_and_flown_again(tmp_path, capsys):
    p = tmp_path / "s.toml"
    p.write_text(SPEC)
    out = tmp_path / "out"
    first = run(p, out)
    victim = sorted((out / ROWS_DIR).glob("*.parquet"))[2]
    victim.write_bytes(victim.read_bytes()[:40])  # truncated on disk
    capsys.readouterr()
    second = run(p, out)
    assert (second.flown, second.skipped) == (1, 5)
    aside = victim.with_name(victim.name + CORRUPT_SUFFIX)
    assert aside.is_file() and victim.is_file()
    err = capsys.readouterr().err
    assert err == (
        f"{victim}: not a readable row; set aside as {aside.name}, its flight is flown again\n"
    )
    keep = ("flight_id", "status", "outcome")
    assert [{k: r[k] for k in keep} for r in second.table.to_pylist()] == [
        {k: r[k] for k in keep} for r in first.table.to_pylist()
    ]


def test_results_parquet_has_an_ordinary_files_mode(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(SPEC)
    run(p, tmp_path / "out")
    mode = stat.S_IMODE((tmp_path / "out" / RESULTS_FILE).stat().st_mode)
    assert mode & 0o044 == 0o044  # readable by group and others, as the umask allows


def test_the_console_table_fits_80_columns_without_cutting_a_label(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(SPEC)
    res = run(p, tmp_path / "out")
    console = Console(width=80, record=True, force_terminal=False)
    res.print_summary(console)
    text = console.export_text()
    assert "…" not in text
    assert max(len(line) for line in text.splitlines()) <= 80
    for i, case in enumerate(res.cases):
        assert f"{i}: {case.label}" in text.splitlines()  # each label whole, on its own line


def test_a_categorical_sweep_is_plotted_as_points_not_a_line(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text(SPEC)
    res = run(p, tmp_path / "out")
    import matplotlib.pyplot as plt

    captured = {}
    real_savefig = plt.Figure.savefig

    def keep(fig, *a, **k):
        captured["fig"] = fig
        return real_savefig(fig, *a, **k)

    plt.Figure.savefig = keep
    try:
        report.plot_against("guidance.law", res.marginals["guidance.law"], tmp_path / "x.png")
    finally:
        plt.Figure.savefig = real_savefig
    axes = captured["fig"].axes
    lines = [ln for ax in axes for ln in ax.get_lines() if ln.get_marker() in ("o", "v")]
    assert lines and all(ln.get_linestyle() == "None" for ln in lines)
    ticks = [t.get_text() for t in captured["fig"].axes[1].get_xticklabels()]
    assert ticks == [g.values[0][1] for g in res.marginals["guidance.law"]]
    assert sorted(ticks) == ["contour-only", "paper", "vfh"]


def test_a_spec_set_table_fixes_keys_for_every_case(tmp_path):
    from noeflight.campaign.spec import load_spec

    p = tmp_path / "s.toml"
    p.write_text(
        'base = "fig7"\nflights_per_case = 2\n[set]\n"variation.size_scale" = [0.85, 1.15]\n'
        '"variation.object_shift_m" = 5.0\n[sweep]\n"guidance.law" = ["paper", "vfh"]\n'
    )
    cases = load_spec(p).cases()
    assert [c.overrides for c in cases] == [
        (
            "variation.size_scale=[0.85, 1.15]",
            "variation.object_shift_m=5.0",
            'guidance.law="paper"',
        ),
        ("variation.size_scale=[0.85, 1.15]", "variation.object_shift_m=5.0", 'guidance.law="vfh"'),
    ]
    assert [c.values for c in cases] == [(("guidance.law", "paper"),), (("guidance.law", "vfh"),)]


@pytest.mark.parametrize(
    ("table", "words"),
    [
        ('[set]\n"guidance.law" = "paper"\n[sweep]\n"guidance.law" = ["vfh"]\n', "is swept too"),
        ('[set]\n"seed" = 3\n', "cannot be set here"),
        ('[set]\n"flight.speed_kt" = {a = 1}\n', "must be a number"),
        ("set = 3\n", "set: must be a table"),
    ],
)
def test_a_bad_set_table_is_refused_in_one_line(tmp_path, table, words):
    from noeflight.campaign.spec import load_spec
    from noeflight.scenario import ScenarioError

    p = tmp_path / "s.toml"
    p.write_text('base = "fig7"\n' + table)
    with pytest.raises(ScenarioError) as e:
        load_spec(p)
    assert any(words in line and line.startswith("s.toml: ") for line in e.value.problems)
