"""The accuracy report script runs and writes its two outputs (a tiny batch, no Blender)."""

from tests.core.support import script_module


def test_accuracy_report_writes_markdown_and_chart(tmp_path):
    module = script_module("accuracy_report")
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
