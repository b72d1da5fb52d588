"""Reading and post-processing logs (thesis §3.2): clear errors, hand-computed offsets, the filter."""
import numpy as np
import pytest
from ballscrew_cosim.calibration.measured_data import (
    load_measured,
    lowpass,
    post_process,
    read_log,
    resample,
)
from ballscrew_rig import UserInputError

HEADER = "time_s," + ",".join(f"T{i}" for i in range(1, 19))


def _write(path, rows):
    path.write_text(HEADER + "\n" + "\n".join(",".join(str(v) for v in r) for r in rows) + "\n")
    return path


def _rows(n=5):
    return [[float(k)] + [20.0 + 0.1 * i + 0.01 * k for i in range(18)] for k in range(n)]


def test_missing_column_names_file_and_column(tmp_path):
    p = tmp_path / "log.csv"
    p.write_text("time_s,T1,T11\n0,20,20\n1,20,20\n")
    with pytest.raises(UserInputError) as err:
        read_log(p, ["T1"])
    assert str(p) in str(err.value) and "T12" in str(err.value)


def test_nan_names_column_and_file_lines(tmp_path):
    rows = _rows(6)
    rows[2][5] = "nan"      # T5, data row 3 -> file line 4
    rows[4][5] = ""         # file line 6
    p = _write(tmp_path / "log.csv", rows)
    with pytest.raises(UserInputError) as err:
        read_log(p, ["T5"])
    msg = str(err.value)
    assert "'T5'" in msg and "line(s) 4, 6" in msg and str(p) in msg


def test_non_monotonic_time_names_rows(tmp_path):
    rows = _rows(6)
    rows[3][0] = 1.0        # time 0,1,2,1,4,5 -> file line 5 goes back
    p = _write(tmp_path / "log.csv", rows)
    with pytest.raises(UserInputError) as err:
        read_log(p, ["T1"])
    assert "'time_s'" in str(err.value) and "line(s) 5" in str(err.value)


def test_post_processing_section_3_2_by_hand(tmp_path):
    p = _write(tmp_path / "log.csv", _rows(4))
    frame = read_log(p, ["T1", "T15"])
    log = post_process(frame, ["T1", "T15"])
    # ambient = mean(T11(0), T12(0)) = mean(21.0, 21.1) = 21.05; T1(0) = 20.0 -> offset -1.05
    assert log.ambient_degC == pytest.approx(21.05)
    assert log.offsets_K["T1"] == pytest.approx(-1.05)
    assert log.temperatures_degC[:, 0] == pytest.approx(21.05 + 0.01 * np.arange(4))
    assert log.temperatures_degC[0, 1] == pytest.approx(21.05)


def test_zero_phase_butterworth_keeps_ramp_removes_fast_wiggle():
    t = np.arange(0.0, 3600.0, 1.0)
    ramp = 20.0 + 5.0 * t / 3600.0
    noisy = ramp + 0.5 * np.sin(2 * np.pi * t / 10.0)
    out = lowpass(t, noisy, cutoff_period_s=120.0, order=2)
    inner = slice(300, -300)
    # a 10 s wiggle is 12x above the cutoff: two 2nd-order passes attenuate it by ~(1/12^2)^2 = 1/20736
    assert np.max(np.abs(out[inner] - ramp[inner])) < 1e-3
    # zero phase: no lag of the ramp (a causal filter would lag it by ~ cutoff / (2 pi) ~ 20 s = 0.03 K)
    assert np.mean(out[inner] - ramp[inner]) == pytest.approx(0.0, abs=1e-4)


def test_resample_linear_and_beyond_end_error(tmp_path):
    t = np.array([0.0, 10.0, 20.0])
    v = np.array([[20.0], [21.0], [23.0]])
    assert resample(t, v, np.array([5.0, 15.0]))[:, 0] == pytest.approx([20.5, 22.0])
    with pytest.raises(UserInputError, match="covers 0..20 s"):
        resample(t, v, np.array([10.0, 30.0]), "x.csv")


def test_load_measured_resamples_to_model_increments(tmp_path):
    p = _write(tmp_path / "log.csv", _rows(13))
    _, values = load_measured(p, ["T1"], np.array([6.0, 12.0]))
    assert values[:, 0] == pytest.approx(21.05 + 0.01 * np.array([6.0, 12.0]))
