"""The report (report.html, plots/*.png, trajectory.mot) and the `report` command's bad input."""

import json
import re
import shutil
import webbrowser

import numpy as np
import pytest
from PIL import Image

import spacetime as st
from spacetime.cli import main
from spacetime.views.plots import PLOTS, plots_for

XML_NAMESPACES = {"http://www.w3.org/1999/xhtml", "http://www.w3.org/2000/svg"}  # names, never fetched


@pytest.fixture(scope="module")
def passive(tmp_path_factory):
    folder = tmp_path_factory.mktemp("report") / "passive"
    assert main(["simulate", "passive-walker", "--steps", "3", "--quiet", "--out", str(folder)]) == 0
    return st.load_results(folder)


def test_simulate_writes_the_report_its_plots_and_the_motion_file(passive):
    folder = passive.folder
    names = plots_for(passive)  # a walker on its stance foot: no floating base, contact forces or force elements
    assert names == [name for name in PLOTS if name not in ("base_motion", "contact_forces", "element_states",
                                                            "muscle_activations", "muscle_forces",
                                                            "ground_reaction_forces")]
    assert not (folder / "plots" / "contact_forces.png").exists()
    for name in names:
        with Image.open(folder / "plots" / f"{name}.png") as image:
            assert image.format == "PNG" and image.size[0] >= 700  # 150 dpi figures
    header, labels, table = st.io.read_opensim_motion(folder / "trajectory.mot")
    assert labels == ["time", "root_joint", "hip_joint"] and int(header["nRows"]) == passive["nodes"]
    np.testing.assert_allclose(table[:, 1:], np.degrees(passive.q), rtol=1e-11)
    page = (folder / "report.html").read_text()
    assert all(f'id="plot-{name}"' in page for name in names) and 'id="plot-base_motion"' not in page
    assert f"{passive['period_s']:.6g} s" in page  # the summary's numbers are result.json's
    for z in passive.floquet_multipliers:
        assert f"{abs(z):.6f}" in page
    assert 'id="animation"' in page and "4 consecutive steps" in page


def test_the_report_loads_nothing_from_the_network(passive):
    """Every http(s) address in the page (script included) is an XML namespace name, none is loaded."""
    page = (passive.folder / "report.html").read_text()
    assert set(re.findall(r"https?://[^\s\"'<>)\\&]+", page)) <= XML_NAMESPACES
    assert not re.search(r"""(src|href)\s*=\s*["']?(https?:)?//""", page)
    assert "<script src" not in page and "<link" not in page


def test_the_report_command_rewrites_the_report(passive, tmp_path, capsys):
    folder = tmp_path / "copy"
    shutil.copytree(passive.folder, folder)
    (folder / "report.html").unlink()
    assert main(["report", str(folder), "--steps", "2"]) == 0
    assert capsys.readouterr().out == f"{folder / 'report.html'}\n"
    assert "2 consecutive steps" in (folder / "report.html").read_text()


def test_no_browser_still_writes_the_report_and_prints_its_path(passive, tmp_path, capsys, monkeypatch):
    def no_browser(*args, **kwargs):
        raise webbrowser.Error("could not locate runnable browser")
    monkeypatch.setattr(webbrowser, "get", no_browser)
    folder = tmp_path / "copy"
    shutil.copytree(passive.folder, folder)
    assert main(["report", str(folder), "--open"]) == 0
    out, err = capsys.readouterr()
    report = folder / "report.html"
    assert out == f"{report}\n" and err == f"spacetime: no web browser found; open {report} in one\n"
    assert report.is_file()


def test_no_report_writes_the_results_and_the_motion_file_only(tmp_path, capsys):
    folder = tmp_path / "bare"
    assert main(["simulate", "passive-walker", "--steps", "2", "--quiet", "--no-report", "--out", str(folder)]) == 0
    assert sorted(p.name for p in folder.iterdir()) == ["result.json", "trajectory.csv", "trajectory.mot",
                                                      "trajectory.npz"]


def test_a_folder_without_a_model_gets_a_report_without_animation(passive, tmp_path):
    folder = tmp_path / "modelless"
    shutil.copytree(passive.folder, folder)
    metadata = json.loads((folder / "result.json").read_text())
    metadata.update(model=None, kind="solve", iterations=1, solve_time_s=0.1, objective=0.0, max_abs_torque=0.0,
                    max_constraint_violation=0.0, violations=[], problem_file=None, ipopt={})
    (folder / "result.json").write_text(json.dumps(metadata))
    page = st.write_report(st.load_results(folder)).read_text()
    assert "No 3-D animation:" in page and "records no model to draw the motion with" in page
    assert 'id="plot-phase_portrait"' in page


@pytest.mark.parametrize("damage, message", [
    (lambda f: shutil.rmtree(f), r"no such results folder"),
    (lambda f: (f / "trajectory.npz").unlink(), r"incomplete results folder, missing trajectory.npz"),
    (lambda f: (f / "result.json").write_text((f / "result.json").read_text()[:100]), r"not readable JSON"),
    (lambda f: (f / "result.json").write_text(json.dumps({**json.loads((f / "result.json").read_text()),
                                                          "format_version": 0})),
     r"format_version 0; this spacetime reads versions 1, 2"),
], ids=["missing", "half-written", "truncated", "older-format"])
def test_report_and_view_refuse_a_bad_folder_in_one_line(passive, tmp_path, capsys, damage, message):
    folder = tmp_path / "damaged"
    shutil.copytree(passive.folder, folder)
    damage(folder)
    for command in (["report", str(folder)], ["view", str(folder), "--no-browser"]):
        assert main(command) == 2
        err = capsys.readouterr().err
        assert err.startswith(f"spacetime: error: {folder}") and err.count("\n") == 1
        assert re.search(message, err)
