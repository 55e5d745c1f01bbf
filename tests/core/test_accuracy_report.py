"""The accuracy report script runs and writes its two outputs (a tiny batch, no Blender)."""

import importlib.util
import pathlib

ROOT = pathlib.Path(__file__).resolve().parents[2]


def test_accuracy_report_writes_markdown_and_chart(tmp_path):
    spec = importlib.util.spec_from_file_location(
        "accuracy_report", ROOT / "scripts" / "accuracy_report.py"
    )
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    assert (
        module.main(
            ["--quick", "--no-blender", "--out", str(tmp_path), "--cases", "sphere", "thin torus"]
        )
        == 0
    )
    text = (tmp_path / "accuracy.md").read_text()
    assert "| sphere | stable float64 (default) |" in text
    assert "Sturm" in text
    assert (tmp_path / "accuracy.png").stat().st_size > 10_000
