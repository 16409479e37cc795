"""Bad measured files: each a clear error naming the record and what is wrong, nothing written."""

from __future__ import annotations

import json

import numpy as np
import pytest

from _meas_common import small_records
from railcorr.cli import main
from railcorr.measurement.readers import read_test
from railcorr.measurement.records import MeasurementError
from railcorr.measurement.uff_io import time_uff_datasets, write_time_uff


def _write_sets(path, sets):
    from pyuff.datasets.dataset_58 import _write58

    with open(path, "w") as fh:
        for d in sets:
            _write58(fh, d)


def _good_sets():
    force, acc, fs, rows, ref = small_records()
    return list(time_uff_datasets(force, acc, fs, rows, ref))


def _cli_fails(path, tmp_path, capsys, *needles):
    out = tmp_path / "out"
    assert main(["import", str(path), "--out", str(out)]) == 2
    err = capsys.readouterr().err
    for needle in needles:
        assert needle in err, err
    assert not out.exists(), "a failed import must write nothing"
    return err


def test_good_small_file_reads(tmp_path):
    force, acc, fs, rows, ref = small_records()
    path = write_time_uff(tmp_path / "ok.uff", force, acc, fs, rows, ref)
    rec = read_test([path])
    assert rec.impact_count == 2 and len(rec.channels) == 2 and rec.sample_rate_hz == fs
    np.testing.assert_allclose(rec.acceleration_m_per_s2, acc, rtol=1e-10, atol=1e-14)


def test_binary_58b_reads_exactly(tmp_path):
    import pyuff

    force, acc, fs, rows, ref = small_records()
    sets = _good_sets()
    for d in sets:
        d["binary"] = 1
    path = tmp_path / "binary.uff"
    pyuff.UFF(str(path)).write_sets(sets, mode="add")
    rec = read_test([path])
    # doubles written as bytes: no rounding at all
    np.testing.assert_array_equal(rec.acceleration_m_per_s2, acc)
    np.testing.assert_array_equal(rec.force_n, force)
    cut = tmp_path / "binary_cut.uff"
    cut.write_bytes(path.read_bytes()[:3000])
    with pytest.raises(MeasurementError, match="truncated"):
        read_test([cut])


def test_truncated_uff(tmp_path, capsys):
    force, acc, fs, rows, ref = small_records()
    path = write_time_uff(tmp_path / "full.uff", force, acc, fs, rows, ref)
    data = path.read_bytes()
    cut = tmp_path / "truncated.uff"
    cut.write_bytes(data[: int(len(data) * 0.6)])
    with pytest.raises(MeasurementError) as exc:
        read_test([cut])
    assert "truncated" in exc.value.message and "truncated.uff record" in exc.value.where
    _cli_fails(cut, tmp_path, capsys, "truncated.uff record", "truncated")


def test_wrong_dataset_type(tmp_path, capsys):
    import pyuff

    sets = _good_sets()
    frf = pyuff.prepare_58(
        binary=0, func_type=4, rsp_node=2, rsp_dir=1, ref_node=1, ref_dir=1, ord_data_type=6, num_pts=8,
        abscissa_spacing=1, abscissa_min=0.0, abscissa_inc=1.0, abscissa_spec_data_type=18,
        ordinate_spec_data_type=8, orddenom_spec_data_type=13, data=np.ones(8, complex), x=np.arange(8.0),
    )
    path = tmp_path / "frf_in_test.uff"
    _write_sets(path, sets[:2] + [frf])
    with pytest.raises(MeasurementError) as exc:
        read_test([path])
    assert exc.value.where == "frf_in_test.uff record 3" and exc.value.field == "function type"
    assert "frequency response function" in exc.value.message
    _cli_fails(path, tmp_path, capsys, "record 3", "function type")

    # a dataset that is not 58 at all (55: mode shapes)
    modes = tmp_path / "modes.uff"
    u = pyuff.UFF(str(modes))
    u.write_sets(pyuff.prepare_55(
        id1="m", model_type=1, analysis_type=2, data_ch=2, spec_data_type=8, data_type=2, n_data_per_node=3,
        r1=np.ones(2), r2=np.zeros(2), r3=np.zeros(2), load_case=1, mode_n=1, freq=10.0, modal_m=1.0,
        modal_damp_vis=0.0, modal_damp_his=0.0, node_nums=np.array([1, 2])), mode="add")
    with pytest.raises(MeasurementError) as exc:
        read_test([modes])
    assert exc.value.field == "dataset type" and "dataset 55" in exc.value.message


def test_missing_force_channel(tmp_path, capsys):
    sets = [d for d in _good_sets() if d["ordinate_spec_data_type"] != 13]
    path = tmp_path / "no_force.uff"
    _write_sets(path, sets)
    with pytest.raises(MeasurementError) as exc:
        read_test([path])
    assert exc.value.field == "force channel" and "no force record" in exc.value.message
    _cli_fails(path, tmp_path, capsys, "force channel")


def test_mismatched_sample_rates(tmp_path, capsys):
    sets = _good_sets()
    sets[2]["abscissa_inc"] = 1.0 / 2048.0
    sets[2]["x"] = np.arange(sets[2]["data"].size) / 2048.0
    path = tmp_path / "rates.uff"
    _write_sets(path, sets)
    with pytest.raises(MeasurementError) as exc:
        read_test([path])
    assert exc.value.where == "rates.uff record 3" and exc.value.field == "sample rate"
    assert "2048" in exc.value.message and "4096" in exc.value.message
    _cli_fails(path, tmp_path, capsys, "rates.uff record 3", "sample rate")


def test_nan_samples(tmp_path, capsys):
    sets = _good_sets()
    sets[1]["data"] = sets[1]["data"].copy()
    sets[1]["data"][100] = np.nan
    path = tmp_path / "nan.uff"
    _write_sets(path, sets)
    with pytest.raises(MeasurementError) as exc:
        read_test([path])
    assert exc.value.where == "nan.uff record 2" and exc.value.field == "samples"
    assert "index 100" in exc.value.message
    _cli_fails(path, tmp_path, capsys, "nan.uff record 2", "NaN")


def test_csv_without_units(tmp_path, capsys):
    path = tmp_path / "no_units.csv"
    path.write_text("time [s],force 1+x,acceleration 1+x [m/s^2]\n0,0,0\n0.001,1,2\n")
    with pytest.raises(MeasurementError) as exc:
        read_test([path])
    assert exc.value.where == "no_units.csv column 2 'force 1+x'" and exc.value.field == "unit"
    _cli_fails(path, tmp_path, capsys, "column 2", "unit")


def test_csv_and_npz_read_like_uff(tmp_path):
    force, acc, fs, rows, ref = small_records(impacts=2)
    uff = read_test([write_time_uff(tmp_path / "a.uff", force, acc, fs, rows, ref)])
    n = force.shape[1]
    lines = ["impact [-],time [ms],force 1+x [kN],acceleration 1+x [m/s^2],acceleration 2-x [g]"]
    for k in range(2):
        for i in range(n):
            vals = (1e3 * i / fs, force[k, i] / 1e3, acc[k, 0, i], -acc[k, 1, i] / 9.80665)
            lines.append(f"{k + 1}," + ",".join(repr(float(v)) for v in vals))
    csv_path = tmp_path / "a.csv"
    csv_path.write_text("\n".join(lines) + "\n")
    csv = read_test([csv_path])
    np.testing.assert_allclose(csv.force_n, uff.force_n, rtol=1e-9, atol=1e-12)
    assert [c.direction for c in csv.channels] == [1, -1]
    np.testing.assert_allclose(csv.acceleration_m_per_s2[:, 1], -uff.acceleration_m_per_s2[:, 1], rtol=1e-9, atol=1e-12)
    npz_path = tmp_path / "a.npz"
    np.savez(npz_path, sample_rate_hz=fs, force_n=force, acceleration_m_per_s2=acc, nodes=[1, 2], directions=[1, 1],
             force_node=1, force_direction=1)
    npz = read_test([npz_path])
    np.testing.assert_allclose(npz.acceleration_m_per_s2, uff.acceleration_m_per_s2, rtol=1e-10, atol=1e-14)
    # one file per impact makes the same test
    one = [tmp_path / "i1.npz", tmp_path / "i2.npz"]
    for k, p in enumerate(one):
        np.savez(p, sample_rate_hz=fs, force_n=force[k], acceleration_m_per_s2=acc[k], nodes=[1, 2],
                 directions=[1, 1], force_node=1, force_direction=1)
    split = read_test(one)
    assert split.impact_count == 2
    np.testing.assert_allclose(split.force_n, npz.force_n)


def test_fit_spec_errors_name_the_field(tmp_path, capsys):
    spec = {"kind": "fit", "measurement": {"path": "x"}, "model": {"preset": "paper-rig"}, "band_hz": [100, 2000],
            "parameters": [{"path": "model.custom_constraint.longitudinal_stiffness_n_per_m", "bounds": [1, 2]}]}
    path = tmp_path / "fit.json"
    path.write_text(json.dumps(spec))
    assert main(["run", str(path)]) == 2
    err = capsys.readouterr().err
    assert "parameters.0.path" in err and "not a numeric field" in err
