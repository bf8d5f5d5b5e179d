"""Radiated sound of a run: monopole pressure, WAV files and spectrograms.

The glottis radiates as a monopole source of volume velocity Q(t) (the whole-glottis
``flow_rate``), so at a distance r in free field

    p(t) = rho / (4 pi r) dQ/dt                                   [Pa]

(retarded time ignored: the delay r/c is a constant shift).  Q = 0 while the glottis is closed,
so p stays defined through the closed phase, unlike in the seed (section 4) where the pressure
came from the flow field and only existed while the glottis was open.

The model stops the flow abruptly when the gap falls below the closure gap, a step in Q whose
derivative would be a spike of height step/dt: a raw dQ/dt (and its SPL) grows without limit as
the time step shrinks.  The pressure is therefore computed from the flow band-limited to
``bandwidth`` (default 5 kHz: a Gaussian filter, zero phase and free of overshoot, with its
-3 dB point at ``bandwidth``), which makes it converge under time-step refinement.
``bandwidth=None`` gives the raw derivative.
"""
from __future__ import annotations

from fractions import Fraction
from pathlib import Path

import numpy as np
import xarray as xr

# scipy's ndimage, signal and io are imported where they are used: scipy.signal alone costs
# about 1.5 CPU s of import, more than a short simulation (docs/performance.md, "Start-up")

from .dataset import check_variables
from ..io.output import atomic_path

#: reference pressure of sound pressure levels [Pa]
P_REF = 20e-6
#: bandwidth of the flow used for the radiated pressure and the MFDR [Hz]
DEFAULT_BANDWIDTH = 5000.0


def auto_bandwidth(ds: xr.Dataset) -> float | None:
    """The flow band limit [Hz] of ``bandwidth="auto"`` (``measures.vibration_measures`` and the
    figures): None (the raw flow) for the cavity and pressure inlets, whose flow falls to zero
    smoothly at closure, ``DEFAULT_BANDWIDTH`` for the flow inlet, whose flow stops with a step."""
    return None if str(ds.attrs.get("param_inlet", "flow")) in ("cavity", "pressure") else DEFAULT_BANDWIDTH


def sound_note(ds: xr.Dataset) -> str | None:
    """A one-line label for the sound of a run whose radiation is dominated by the closure switch
    (inlet = flow and the glottis closes: the flow stops and restarts with a step), else None."""
    if str(ds.attrs.get("param_inlet", "flow")) != "flow" or "gap" not in ds.variables:
        return None
    if float(np.nanmin(np.asarray(ds["gap"].values, dtype=float))) > float(ds.attrs.get("param_g_closure", 0.0)):
        return None
    return ("inlet = flow: this sound is dominated by the closure switch (the rigid source's flow stops "
            "and restarts with a step at every closure), not by the folds; docs/measures.md, "
            "'Voice measures'; the cavity inlet (make seed: results/sim_cavity.wav) has a smooth closure")


def band_limited_flow(ds: xr.Dataset, bandwidth: float | None = DEFAULT_BANDWIDTH) -> np.ndarray:
    """The run's ``flow_rate`` [m^3/s] low-passed at ``bandwidth`` [Hz]: Gaussian smoothing with
    sigma = sqrt(ln 2 / 2) / (pi bandwidth), whose gain is -3 dB at ``bandwidth``.

    Raises ValueError if the samples are too coarse: the sample rate must be at least 4 x bandwidth.
    """
    check_variables(ds, ["flow_rate"])
    t = np.asarray(ds["time"].values, dtype=float)
    Q = np.asarray(ds["flow_rate"].values, dtype=float)
    if bandwidth is None:
        return Q
    if not (np.isfinite(bandwidth) and bandwidth > 0):
        raise ValueError(f"bandwidth = {bandwidth!r} Hz is out of range: must be > 0")
    if len(t) < 16:
        raise ValueError(f"run of {len(t)} samples is too short to band-limit (needs at least 16)")
    fs = 1.0 / float(np.median(np.diff(t)))
    if fs < 4 * bandwidth:
        raise ValueError(f"bandwidth = {bandwidth:g} Hz needs samples at >= {4 * bandwidth:g} Hz; the run has "
                         f"{fs:.4g} Hz (lower output_every)")
    sigma = np.sqrt(np.log(2) / 2) / (np.pi * bandwidth) * fs     # in samples
    from scipy.ndimage import gaussian_filter1d

    return gaussian_filter1d(Q, sigma, mode="nearest")


def air_density(ds: xr.Dataset) -> float:
    """Air density [kg/m^3] from the run's ``param_rho`` (or ``rho``) attribute."""
    for key in ("param_rho", "rho"):
        if key in ds.attrs:
            return float(ds.attrs[key])
    raise ValueError("run Dataset has no air density attribute: expected 'param_rho' or 'rho'")


def radiated_pressure(ds: xr.Dataset, r: float = 0.2,
                      bandwidth: float | None = DEFAULT_BANDWIDTH) -> xr.DataArray:
    """Acoustic pressure [Pa] at distance ``r`` [m] from the glottis, p = rho/(4 pi r) dQ/dt,
    with Q band-limited to ``bandwidth`` [Hz] (None: raw).

    Parameters
    ----------
    ds : xarray.Dataset
        A run with ``time`` [s] and ``flow_rate`` [m^3/s].
    r : float
        Distance from the source [m] (the seed's Fig. 6 used 0.2 m).

    Returns
    -------
    xarray.DataArray on ``time``, units Pa.
    """
    if not (np.isfinite(r) and r > 0):
        raise ValueError(f"r = {r!r} m is out of range: must be > 0")
    t = np.asarray(ds["time"].values, dtype=float)
    Q = band_limited_flow(ds, bandwidth)
    p = air_density(ds) / (4 * np.pi * r) * np.gradient(Q, t)
    return xr.DataArray(p, coords={"time": ds["time"]}, dims="time", name="pressure",
                        attrs={"units": "Pa", "long_name": "radiated acoustic pressure (monopole)",
                               "distance": r, "distance_units": "m",
                               "bandwidth": float(bandwidth) if bandwidth is not None else "none",
                               "bandwidth_units": "Hz"})


def _as_pressure(obj, r: float) -> xr.DataArray:
    if isinstance(obj, xr.Dataset):
        return radiated_pressure(obj, r)
    if isinstance(obj, xr.DataArray) and "time" in obj.coords:
        return obj
    raise ValueError("expected a run Dataset or a pressure DataArray with a 'time' coordinate")


def resample(p: xr.DataArray, sample_rate: float) -> np.ndarray:
    """Samples of ``p`` at ``sample_rate`` [Hz] from its start, band-limited (polyphase filter).

    The (nearly uniform) input is first interpolated onto a uniform grid whose rate is
    ``sample_rate * down / up`` for the small fraction up/down closest to sample_rate / input
    rate, then resampled by :func:`scipy.signal.resample_poly` with its anti-aliasing filter.
    """
    t = np.asarray(p["time"].values, dtype=float)
    x = np.asarray(p.values, dtype=float)
    if len(t) < 2:
        raise ValueError("pressure has fewer than two samples")
    rate_in = 1.0 / float(np.median(np.diff(t)))
    ratio = Fraction(sample_rate / rate_in).limit_denominator(1000)
    up, down = ratio.numerator, ratio.denominator
    rate_mid = sample_rate * down / up
    n_mid = int(np.floor((t[-1] - t[0]) * rate_mid)) + 1
    x_mid = np.interp(t[0] + np.arange(n_mid) / rate_mid, t, x)
    from scipy.signal import resample_poly

    y = resample_poly(x_mid, up, down)
    n_out = int(np.floor((t[-1] - t[0]) * sample_rate)) + 1
    return y[:n_out]


def pressure_samples(obj, sample_rate, r: float, remove_mean: bool) -> np.ndarray:
    """The radiated pressure at distance ``r`` [m] resampled to ``sample_rate`` [Hz] (checked)."""
    if int(sample_rate) != sample_rate or sample_rate <= 0:
        raise ValueError(f"sample_rate = {sample_rate!r} Hz is out of range: must be a whole number > 0")
    p = _as_pressure(obj, r)
    if not np.all(np.isfinite(p.values)):
        raise ValueError("pressure contains non-finite values (did the run blow up?)")
    y = resample(p, float(sample_rate))
    return y - y.mean() if remove_mean else y


def write_wav(obj, path, sample_rate: int = 44100, *, r: float = 0.2, peak: float = 0.9,
              remove_mean: bool = True, silence: float = 1e-9) -> Path:
    """Write the radiated pressure as a 16-bit mono WAV file, atomically.

    Parameters
    ----------
    obj : xarray.Dataset or xarray.DataArray
        A run (its pressure at distance ``r`` is computed) or a pressure [Pa] on ``time``.
    path : str or Path
        File to write (parent directories are created); written to a temporary file beside it
        and renamed into place.
    sample_rate : int
        Output sample rate [Hz].
    r : float
        Distance [m] when ``obj`` is a run.
    peak : float
        The largest |sample| is scaled to this fraction of full scale (0 < peak <= 1), so the
        signal is never clipped.
    remove_mean : bool
        Subtract the mean first (a DC offset is inaudible and wastes range).
    silence : float
        A signal whose largest |p| is below this [Pa] (round-off of a constant flow) is written
        as silence rather than scaled up to full range.

    Returns
    -------
    Path of the written file.
    """
    if not 0 < peak <= 1:
        raise ValueError(f"peak = {peak!r} is out of range: must be in (0, 1]")
    y = pressure_samples(obj, sample_rate, r, remove_mean)
    top = np.max(np.abs(y)) if len(y) else 0.0
    scale = peak * 32767 / top if top > silence else 0.0
    data = np.round(y * scale).astype(np.int16)
    path = Path(path)
    from scipy.io import wavfile

    with atomic_path(path) as tmp:
        wavfile.write(tmp, int(sample_rate), data)
    return path


def write_calibrated_wav(obj, path, sample_rate: int = 44100, *, r: float = 0.2,
                         remove_mean: bool = True) -> Path:
    """Write the radiated pressure as a 32-bit float mono WAV whose samples are the pressure in
    pascals at distance ``r`` [m] (not normalised), atomically.

    This is the convention of Praat: a sound's samples are sound pressure in Pa, so Praat's
    intensity (dB re 20 uPa) of this file is the sound pressure level of the run.  A WAV reader
    that expects samples in [-1, 1] sees quiet sound (|p| of a voice at 0.2 m is well below 1 Pa);
    :func:`write_wav` writes the normalised 16-bit file for listening.

    Parameters as :func:`write_wav`; ``remove_mean`` subtracts the mean (the acoustic pressure of
    a periodic flow has zero mean; the mean of a finite window is round-off and transient).
    """
    y = pressure_samples(obj, sample_rate, r, remove_mean)
    path = Path(path)
    from scipy.io import wavfile

    with atomic_path(path) as tmp:
        wavfile.write(tmp, int(sample_rate), y.astype(np.float32))
    return path


def spectrogram(obj, *, r: float = 0.2, window_duration: float = 0.04, overlap: float = 0.75,
                fmax: float | None = None) -> xr.DataArray:
    """Power spectral density of the radiated pressure in dB re (20 uPa)^2/Hz on (frequency, time).

    Parameters
    ----------
    obj : run Dataset or pressure DataArray [Pa]
    r : distance [m] when ``obj`` is a run
    window_duration : length of the Hann window [s] (0.04 s resolves 25 Hz)
    overlap : fraction of the window shared by neighbouring segments
    fmax : drop frequencies above this [Hz]
    """
    p = _as_pressure(obj, r)
    t = np.asarray(p["time"].values, dtype=float)
    rate = 1.0 / float(np.median(np.diff(t)))
    x = np.interp(t[0] + np.arange(int((t[-1] - t[0]) * rate) + 1) / rate, t, p.values)
    nperseg = max(16, min(int(round(window_duration * rate)), len(x)))
    hop = max(1, int(round(nperseg * (1 - overlap))))
    from scipy.signal import ShortTimeFFT

    stft = ShortTimeFFT.from_window("hann", rate, nperseg, nperseg - hop, scale_to="psd",
                                    fft_mode="onesided2X")
    S = stft.spectrogram(x - x.mean())
    # only the segments that lie wholly inside the signal (no zero padding at the ends)
    slices = np.arange(stft.p_min, stft.p_max(len(x)))
    times = stft.t(len(x))
    keep = (slices >= stft.lower_border_end[1]) & (slices < stft.upper_border_begin(len(x))[1])
    if not keep.any():
        keep[:] = True
    f = stft.f
    fsel = f <= fmax if fmax else np.ones_like(f, bool)
    db = 10 * np.log10(np.maximum(S[np.ix_(fsel, keep)], 1e-30) / P_REF**2)
    return xr.DataArray(db, dims=("frequency", "time"),
                        coords={"frequency": ("frequency", f[fsel], {"units": "Hz"}),
                                "time": ("time", t[0] + times[keep], {"units": "s"})},
                        name="psd", attrs={"units": "dB re (20 uPa)^2/Hz",
                                           "long_name": "power spectral density of the radiated pressure"})
