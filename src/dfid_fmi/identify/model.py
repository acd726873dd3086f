"""LinearModel: the linear plant model Ĝ both DFID methods run on."""

from __future__ import annotations

import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from scipy import signal

from ..errors import DfidConfigError, DriveError

__all__ = ["LinearModel", "fir_filter"]


def fir_filter(taps: np.ndarray, drive: np.ndarray) -> np.ndarray:
    """Causal FIR bank: ``y[k, p] = Σ_m Σ_q taps[q, p, m] · drive[k − q, m]`` (zero initial state).

    Parameters
    ----------
    taps : ndarray, shape (Q, P, M)
    drive : ndarray, shape (K, M)

    Returns
    -------
    ndarray, shape (K, P)
    """
    taps = np.asarray(taps, dtype=np.float64)
    drive = np.asarray(drive, dtype=np.float64)
    if drive.ndim == 1:
        drive = drive[:, None]
    if taps.ndim != 3:
        raise DfidConfigError(f"taps must have shape (Q, P, M), got {taps.shape}", field="taps")
    q, p, m = taps.shape
    if drive.shape[1] != m:
        raise DriveError(f"drive has {drive.shape[1]} channels but the model has {m} inputs")
    k = drive.shape[0]
    out = np.zeros((k, p))
    for j in range(m):
        for i in range(p):
            out[:, i] += signal.oaconvolve(drive[:, j], taps[:, i, j])[:k]
    return out


@dataclass
class LinearModel:
    """A linear (FIR) model of a rig around its operating point.

    Attributes
    ----------
    taps : ndarray, shape (Q, P, M)
        Impulse response [output unit / input unit] per sample: ``taps[q, p, m]`` is the response
        of output ``p`` at row ``k+q`` to a unit drive value on input ``m`` held over row ``k``
        (the rig's sample convention; ``taps[0]`` is the direct feedthrough).
    step_size : float
        Sample time [s].
    inputs, outputs : tuple of str
        Channel names (the rig's variable names).
    method : str
        How the model was made (``"lms"``, ``"ls"``, ``"h1"``, ``"linearize"``, ...).
    operating_point : ndarray, shape (P,)
        Output of the rig under a zero drive (the deviation model is added to it).
    frequencies_hz : ndarray, shape (F,), optional
        Frequency grid of ``frf`` / ``coherence`` [Hz].
    frf : ndarray, shape (F, P, M), complex, optional
        Frequency response on that grid (measured for H1; from the taps otherwise).
    coherence : ndarray, shape (F, P, M), optional
        Ordinary coherence (H1 only).
    learning_curve_db : ndarray, optional
        NEE [dB] per LMS epoch: shape (epochs,) for one output, (epochs, P) for several.
    quality : dict
        Model quality figures, NEE [dB] of the prediction against the rig response
        (``"identification"``, ``"fresh"``, ``"drive"``).
    info : dict
        Settings used (excitation, taps, epochs, ...), JSON-serializable.
    """

    taps: np.ndarray
    step_size: float
    inputs: tuple = ("u",)
    outputs: tuple = ("y",)
    method: str = ""
    operating_point: np.ndarray | None = None
    frequencies_hz: np.ndarray | None = None
    frf: np.ndarray | None = None
    coherence: np.ndarray | None = None
    learning_curve_db: np.ndarray | None = None
    quality: dict = field(default_factory=dict)
    info: dict = field(default_factory=dict)

    def __post_init__(self):
        taps = np.asarray(self.taps, dtype=np.float64)
        if taps.ndim == 1:
            taps = taps[:, None, None]
        if taps.ndim != 3:
            raise DfidConfigError(f"taps must have shape (Q, P, M), got {taps.shape}", field="taps")
        self.taps = taps
        self.inputs = tuple(self.inputs)
        self.outputs = tuple(self.outputs)
        if len(self.inputs) != taps.shape[2] or len(self.outputs) != taps.shape[1]:
            raise DfidConfigError(f"taps of shape {taps.shape} do not match inputs {self.inputs} and "
                                  f"outputs {self.outputs}", field="taps")
        self.step_size = float(self.step_size)
        if self.operating_point is None:
            self.operating_point = np.zeros(taps.shape[1])
        self.operating_point = np.asarray(self.operating_point, dtype=np.float64).reshape(taps.shape[1])
        if self.frf is None:
            self.frequencies_hz, self.frf = self.frequency_response()
        #: (drive, absolute response) of the identification, when the model was identified (kept by save/load)
        self.data = None
        #: (drive, absolute response) of the white level pilot when the identification used another excitation
        #: (:func:`~dfid_fmi.identify.auto.model_for_target`: a drive-shaped one); kept by save/load
        self.pilot_data = None

    # ------------------------------------------------------------------ basics

    @property
    def n_taps(self) -> int:
        return self.taps.shape[0]

    @property
    def fs(self) -> float:
        """Sample rate [Hz]."""
        return 1.0 / self.step_size

    @property
    def siso_taps(self) -> np.ndarray:
        """The taps as a 1-D array (single-input single-output models only)."""
        if self.taps.shape[1:] != (1, 1):
            raise DfidConfigError(f"the model is {self.taps.shape[1]}x{self.taps.shape[2]}, not SISO", field="taps")
        return self.taps[:, 0, 0]

    def predict(self, drive, *, deviation: bool = False) -> np.ndarray:
        """Response to ``drive`` (K, M) from rest: operating point + FIR (or the deviation only)."""
        y = fir_filter(self.taps, drive)
        return y if deviation else y + self.operating_point

    def frequency_response(self, n_fft: int | None = None):
        """FRF of the taps: ``(frequencies_hz (F,), H (F, P, M))`` on an rfft grid."""
        n_fft = n_fft or max(4096, int(2 ** np.ceil(np.log2(max(self.n_taps, 2)))))
        h = np.fft.rfft(self.taps, n=n_fft, axis=0)
        return np.fft.rfftfreq(n_fft, self.step_size), h

    def to_frd(self):
        """The FRF as a python-control ``FrequencyResponseData`` (omega in rad/s, dt = step)."""
        import control

        f, h = self.frequencies_hz, self.frf
        keep = f > 0
        resp = np.moveaxis(h[keep], 0, -1)  # (P, M, F)
        return control.frd(resp, 2 * np.pi * f[keep], dt=self.step_size)

    # ------------------------------------------------------------------ tables and figures

    def to_pandas(self, what: str = "taps"):
        """A DataFrame: ``"taps"`` (index time [s], one column per output/input pair),
        ``"frf"`` (index frequency [Hz]: magnitude, phase [deg], coherence) or ``"quality"``."""
        import pandas as pd

        pairs = [(p, m) for p in range(len(self.outputs)) for m in range(len(self.inputs))]
        name = (lambda p, m: f"{self.outputs[p]}/{self.inputs[m]}")
        if what == "taps":
            idx = pd.Index(np.arange(self.n_taps) * self.step_size, name="time")
            return pd.DataFrame({name(p, m): self.taps[:, p, m] for p, m in pairs}, index=idx)
        if what == "frf":
            cols = {}
            for p, m in pairs:
                cols[f"{name(p, m)} magnitude"] = np.abs(self.frf[:, p, m])
                cols[f"{name(p, m)} phase_deg"] = np.degrees(np.angle(self.frf[:, p, m]))
                if self.coherence is not None:
                    cols[f"{name(p, m)} coherence"] = self.coherence[:, p, m]
            return pd.DataFrame(cols, index=pd.Index(self.frequencies_hz, name="frequency_hz"))
        if what == "quality":
            return pd.DataFrame([{"method": self.method, "data": k, "nee_db": v} for k, v in self.quality.items()])
        raise DfidConfigError(f"what must be 'taps', 'frf' or 'quality', got {what!r}", field="what")

    def plot(self, fmax_hz: float | None = None, fig=None):
        """Figure: FIR taps, Bode magnitude and phase, coherence (H1) and the LMS learning curve."""
        import matplotlib.pyplot as plt

        panels = ["fir", "mag", "phase"]
        if self.coherence is not None:
            panels.append("coh")
        if self.learning_curve_db is not None:
            panels.append("lms")
        if fig is None:
            fig = plt.figure(figsize=(8, 2.2 * len(panels)), constrained_layout=True)
        axes = fig.subplots(len(panels), 1)
        f = self.frequencies_hz
        fmax = fmax_hz or (self.info.get("band_hz", [0, f[-1]])[1] * 1.5 if self.info.get("band_hz") else f[-1])
        sel = (f > 0) & (f <= fmax)
        for ax, panel in zip(np.atleast_1d(axes), panels):
            for p in range(len(self.outputs)):
                for m in range(len(self.inputs)):
                    label = f"{self.outputs[p]}/{self.inputs[m]}"
                    if panel == "fir":
                        ax.plot(np.arange(self.n_taps) * self.step_size, self.taps[:, p, m], label=label)
                        ax.set_xlabel("lag [s]")
                        ax.set_ylabel("FIR tap")
                    elif panel == "mag":
                        ax.semilogy(f[sel], np.abs(self.frf[sel, p, m]), label=label)
                        ax.set_ylabel("|G|")
                    elif panel == "phase":
                        ax.plot(f[sel], np.degrees(np.unwrap(np.angle(self.frf[sel, p, m]))), label=label)
                        ax.set_ylabel("phase [deg]")
                        ax.set_xlabel("frequency [Hz]")
                    elif panel == "coh":
                        ax.plot(f[sel], self.coherence[sel, p, m], label=label)
                        ax.axhline(0.75, color="r", ls="--", lw=0.8)
                        ax.set_ylim(0, 1.05)
                        ax.set_ylabel("coherence")
                        ax.set_xlabel("frequency [Hz]")
            if panel == "lms":
                ax.plot(np.arange(1, len(self.learning_curve_db) + 1), self.learning_curve_db)
                ax.set_xlabel("epoch")
                ax.set_ylabel("NEE [dB]")
            ax.grid(True, alpha=0.3)
        np.atleast_1d(axes)[0].set_title(f"LinearModel ({self.method}, {self.n_taps} taps)")
        return fig

    # ------------------------------------------------------------------ persistence

    def save(self, path: str | os.PathLike) -> Path:
        """Write the model to a ``.npz`` file (arrays exactly, the identification record too when the model has one;
        metadata as JSON)."""
        path = Path(path)
        arrays = {"taps": self.taps, "operating_point": self.operating_point,
                  "frequencies_hz": self.frequencies_hz, "frf": self.frf}
        if self.coherence is not None:
            arrays["coherence"] = self.coherence
        if self.learning_curve_db is not None:
            arrays["learning_curve_db"] = self.learning_curve_db
        if self.data is not None:        # the identification record: laws that refit on it need it after a resume
            arrays["data_drive"], arrays["data_response"] = (np.asarray(a, dtype=np.float64) for a in self.data)
        if self.pilot_data is not None:
            arrays["pilot_drive"], arrays["pilot_response"] = (np.asarray(a, dtype=np.float64) for a in self.pilot_data)
        meta = {"format": "dfid-fmi LinearModel 1", "step_size": self.step_size, "inputs": list(self.inputs),
                "outputs": list(self.outputs), "method": self.method, "quality": self.quality, "info": self.info}
        from ..files import atomic_write

        return atomic_write(path, lambda tmp: np.savez(tmp, meta=np.array(json.dumps(meta)), **arrays),
                            suffix=".tmp.npz")

    @classmethod
    def load(cls, path: str | os.PathLike) -> "LinearModel":
        """Read a model written by :meth:`save`."""
        import zipfile

        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"model file not found: {path}")
        try:
            with np.load(path, allow_pickle=False) as z:
                meta = json.loads(str(z["meta"]))
                arrays = {k: z[k] for k in z.files if k != "meta"}
        except (OSError, ValueError, KeyError, EOFError, zipfile.BadZipFile) as exc:
            raise DfidConfigError(f"{path} is not a saved model (a .npz written by dfid identify --out)"
                                  + (f": {exc}" if path.suffix.lower() == ".npz" and "pickle" not in str(exc) else ""),
                                  field="path") from None
        if meta.get("format") != "dfid-fmi LinearModel 1":
            raise DfidConfigError(f"{path} is not a dfid-fmi model file (format {meta.get('format')!r})",
                                  field="path")
        model = cls(taps=arrays["taps"], step_size=meta["step_size"], inputs=tuple(meta["inputs"]),
                    outputs=tuple(meta["outputs"]), method=meta["method"],
                    operating_point=arrays["operating_point"], frequencies_hz=arrays["frequencies_hz"],
                    frf=arrays["frf"], coherence=arrays.get("coherence"),
                    learning_curve_db=arrays.get("learning_curve_db"), quality=meta["quality"], info=meta["info"])
        if "data_drive" in arrays and "data_response" in arrays:
            model.data = (arrays["data_drive"], arrays["data_response"])
        if "pilot_drive" in arrays and "pilot_response" in arrays:
            model.pilot_data = (arrays["pilot_drive"], arrays["pilot_response"])
        return model
