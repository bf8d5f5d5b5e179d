"""Our WAV files read by Praat (through praat-parselmouth): the calibrated file is sound pressure
in Pa, so Praat's intensity is our SPL; Praat's F0 is ours."""
from __future__ import annotations

import numpy as np
import parselmouth
import pytest
from parselmouth.praat import call
from scipy.io import wavfile

from phonation_sweep.analysis.measures import vibration_measures
from phonation_sweep.solvers.simulate import simulate
from phonation_sweep.analysis.sound import write_calibrated_wav, write_wav


@pytest.fixture(scope="module")
def run(preset):
    ds = simulate(preset, 2.8, 0.3)
    m = vibration_measures(ds, distance=0.2)
    assert m["state"] == "periodic"
    return ds, m


def test_calibrated_wav_is_float_pressure_and_praat_intensity_is_our_SPL(run, tmp_path):
    ds, m = run
    path = write_calibrated_wav(ds, tmp_path / "pa.wav", r=0.2)
    rate, data = wavfile.read(path)
    assert data.dtype == np.float32 and rate == 44100
    snd = parselmouth.Sound(str(path))
    # Praat: intensity in dB re (2e-5 Pa)^2 of the mean-subtracted signal, in a Kaiser window of
    # 3.2 / minimum_pitch s; averaged as energy over the settled part (window inside the file)
    t0 = float(ds.time[0]) + m["transient_length"]
    window = 3.2 / 100.0
    intensity = snd.to_intensity(minimum_pitch=100.0, subtract_mean=True)
    praat_db = call(intensity, "Get mean", t0 + window / 2, snd.xmax - window / 2, "energy")
    assert praat_db == pytest.approx(m["SPL"], abs=0.5)
    # the same pressure at twice the distance is 6.02 dB quieter: the samples are not normalised
    far = parselmouth.Sound(str(write_calibrated_wav(ds, tmp_path / "far.wav", r=0.4)))
    far_db = call(far.to_intensity(minimum_pitch=100.0), "Get mean", t0 + window / 2, far.xmax - window / 2, "energy")
    assert praat_db - far_db == pytest.approx(20 * np.log10(2), abs=0.01)


@pytest.mark.parametrize("calibrated", [True, False])
def test_praat_F0_of_our_wav_equals_our_F0(run, tmp_path, calibrated):
    ds, m = run
    path = (write_calibrated_wav if calibrated else write_wav)(ds, tmp_path / "v.wav", r=0.2)
    if not calibrated:
        assert wavfile.read(path)[1].dtype == np.int16      # the listening file stays 16-bit, normalised
    snd = parselmouth.Sound(str(path))
    t0 = float(ds.time[0]) + m["transient_length"]
    f0 = call(snd.to_pitch(pitch_floor=75.0, pitch_ceiling=600.0), "Get mean", t0, snd.xmax, "Hertz")
    assert f0 == pytest.approx(m["F0"], rel=1e-3)


def test_cli_audio_calibrated(run, tmp_path, capsys):
    from phonation_sweep.cli import main
    from phonation_sweep.io.output import write_run_atomic

    ds, _ = run
    nc = write_run_atomic(ds, tmp_path / "r.nc")
    assert main(["audio", str(nc), "--calibrated", "--out", str(tmp_path / "pa.wav")]) == 0
    assert "Pa" in capsys.readouterr().out
    assert wavfile.read(tmp_path / "pa.wav")[1].dtype == np.float32
