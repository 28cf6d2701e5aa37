"""Every validation case runs at toy size and reports."""

from validation.__main__ import main
from validation.cases import sec3a_kernel_ratio


def test_sec3a_kernel_ratio_case():
    s = sec3a_kernel_ratio.Settings(
        accel_factors=(1.0,), g11_models=("onishi",), g12_modes=("normalised",)
    )
    frame = sec3a_kernel_ratio.run(s)
    assert len(frame) == 1
    # the default model is 15 % below the paper's DNS value (zww-kernel.md §9)
    assert -0.2 < frame.relative_error.iloc[0] < -0.1
    text = sec3a_kernel_ratio.report(frame)
    assert "(default)" in text and "11.1" in text


def test_validation_cli(tmp_path, capsys):
    assert main(["--out", str(tmp_path), "sec3a_kernel_ratio"]) == 0
    assert (tmp_path / "report.md").exists()
    assert main(["--out", str(tmp_path), "nonexistent"]) == 2
