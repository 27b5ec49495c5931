"""Torch-free inference: an ONNX model + its JSON sidecar behind the Classifier protocol.

This is what runs on the robot. It imports numpy, OpenCV (through preprocess) and
onnxruntime only: never torch (tests/cnn/test_no_torch.py checks it).
"""

from __future__ import annotations

import logging
from collections.abc import Sequence
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from vinenav.cnn.preprocess import preprocess
from vinenav.cnn.sidecar import ModelError, Sidecar, file_sha256, read_sidecar, sidecar_path
from vinenav.core.types import LABELS, Prediction

log = logging.getLogger(__name__)

__all__ = [
    "DEFAULT_MODEL",
    "ModelError",
    "OnnxClassifier",
    "load_classifier",
    "onnx_logits",
    "resolve_model",
    "resolve_providers",
]

#: How far a "probabilities" output may be from a distribution (an INT8 graph's rounding).
PROBABILITY_TOLERANCE = 1e-2


#: The bundled model (INT8 or FP16, <= 10 MB) with its sidecar ``default.json``.
DEFAULT_MODEL: Path = Path(__file__).resolve().parent.parent / "assets" / "models" / "default.onnx"

# Short names accepted on the command line / in configs -> ONNX Runtime provider names.
PROVIDER_ALIASES: dict[str, str] = {
    "cpu": "CPUExecutionProvider",
    "cuda": "CUDAExecutionProvider",
    "tensorrt": "TensorrtExecutionProvider",
    "trt": "TensorrtExecutionProvider",
    "openvino": "OpenVINOExecutionProvider",
}


def resolve_providers(
    providers: Sequence[str], available: Sequence[str], trt_cache_dir: str | Path | None = None
) -> list[str | tuple[str, dict[str, Any]]]:
    """Provider names (or aliases) to ONNX Runtime's provider list, CPU last as fallback.

    TensorRT runs in FP16 (the paper's TensorRT path), with its engines cached in
    ``trt_cache_dir`` if given (a Jetson would otherwise rebuild them at every start); a
    provider this build of ONNX Runtime lacks is an error rather than a silent fall back to
    the CPU.
    """
    if isinstance(providers, str):
        providers = [providers]
    names: list[str] = []
    for p in providers:
        name = PROVIDER_ALIASES.get(p.lower(), p)
        if name not in available:
            raise ModelError(
                f"execution provider {p!r} is not available in this onnxruntime build "
                f"(available: {', '.join(available)}); install onnxruntime-gpu / "
                "onnxruntime-openvino for CUDA, TensorRT or OpenVINO"
            )
        if name not in names:
            names.append(name)
    if not names:
        raise ModelError("no execution provider given (use e.g. CPUExecutionProvider)")
    if "CPUExecutionProvider" not in names:
        names.append("CPUExecutionProvider")
    out: list[str | tuple[str, dict[str, Any]]] = []
    for name in names:
        if name == "TensorrtExecutionProvider":
            trt: dict[str, Any] = {"trt_fp16_enable": True}
            if trt_cache_dir:
                trt |= {
                    "trt_engine_cache_enable": True,
                    "trt_engine_cache_path": str(trt_cache_dir),
                }
            out.append((name, trt))
        else:
            out.append(name)
    return out


class OnnxClassifier:
    """A :class:`vinenav.core.types.Classifier` backed by ONNX Runtime.

    Preprocessing (input size, mean, std) comes from the sidecar ``NAME.json`` next
    to ``NAME.onnx``. The constructor checks the sidecar against the graph and runs
    one warm-up frame, so a broken model fails here and not inside the control loop.
    """

    def __init__(
        self,
        path: str | Path,
        providers: Sequence[str] = ("CPUExecutionProvider",),
        threads: int = 1,
        trt_cache_dir: str | Path | None = None,
    ) -> None:
        import onnxruntime as ort  # heavy; only when a model is actually loaded

        self.path = Path(path)
        if not self.path.is_file():
            raise ModelError(f"{self.path}: model file not found")
        if threads < 1:
            raise ModelError(f"{self.path}: threads must be >= 1, got {threads}")
        self.sidecar: Sidecar = read_sidecar(self.path)
        provider_list = resolve_providers(providers, ort.get_available_providers(), trt_cache_dir)

        opts = ort.SessionOptions()
        # One thread by default: the planner shares a small CPU with the camera driver.
        opts.intra_op_num_threads = threads
        opts.inter_op_num_threads = 1
        opts.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
        opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
        opts.log_severity_level = 3
        try:
            self._session = ort.InferenceSession(
                str(self.path), sess_options=opts, providers=provider_list
            )
        except Exception as exc:  # noqa: BLE001 - ORT raises several private types
            raise ModelError(f"{self.path}: not a loadable ONNX model ({exc})") from exc
        # After the parse, so an unparsable file keeps its plainer message; a file that
        # parses but is not the exported one (cut, replaced) stops here.
        self._check_sha256()

        inputs = self._session.get_inputs()
        outputs = self._session.get_outputs()
        if len(inputs) != 1 or len(outputs) < 1:
            raise ModelError(
                f"{self.path}: expected one input and one output, "
                f"got {len(inputs)} input(s) and {len(outputs)} output(s)"
            )
        self._input_name: str = inputs[0].name
        names = [o.name for o in outputs]
        bearing = self.sidecar.bearing_output
        if bearing and bearing not in names:
            raise ModelError(
                f"{self.path} (sidecar {sidecar_path(self.path).name}): bearing_output "
                f"{bearing!r} is not an output of the graph (outputs: {', '.join(names)})"
            )
        classes = [o for o in outputs if o.name != bearing]
        if not classes:
            raise ModelError(f"{self.path}: the graph has no class output beside {bearing!r}")
        self._output_name: str = classes[0].name
        self._bearing_name: str | None = bearing or None
        outputs = classes
        self._input_dtype = np.float16 if inputs[0].type == "tensor(float16)" else np.float32
        self._check_graph(inputs[0].shape, outputs[0].shape)
        # The start-up check: a real-looking frame through the real preprocessing, so a bad
        # mean/std or a graph that is only finite on zeros fails here, not in the control loop.
        out = self.logits_from_tensor(self.preprocess(probe_frame()))
        self._check_output(out)
        self._check_output_kind(out[0])
        if self._bearing_name is not None:
            b = self._run(self.preprocess(probe_frame()))[1]
            if b is None or b.shape != (1,) or not np.all(np.isfinite(b)):
                raise ModelError(
                    f"{self.path}: bearing output {self._bearing_name!r} must give one finite "
                    f"value per frame, got {None if b is None else b.tolist()}"
                )

    # -- Classifier protocol --------------------------------------------------
    @property
    def labels(self) -> tuple[str, ...]:
        return LABELS

    def predict(self, rgb: np.ndarray) -> np.ndarray:
        """RGB H x W x 3 uint8 -> probabilities (3,) over LABELS (temperature-scaled)."""
        return self.probabilities_from_logits(self.logits(rgb))

    def infer(self, rgb: np.ndarray) -> Prediction:
        """Probabilities, the row bearing (None without a heading output) and confidence."""
        logits, bearing = self._run(self.preprocess(rgb))
        probs = self.probabilities_from_logits(logits[0])
        return Prediction.of(probs, None if bearing is None else float(bearing[0]))

    @property
    def has_heading(self) -> bool:
        return self._bearing_name is not None

    # -- extras ---------------------------------------------------------------
    @property
    def input_size(self) -> tuple[int, int]:
        return self.sidecar.input_size

    @property
    def precision(self) -> str:
        return self.sidecar.precision

    @property
    def providers(self) -> list[str]:
        """Providers the session actually uses, in priority order."""
        return list(self._session.get_providers())

    def preprocess(self, rgb: np.ndarray) -> np.ndarray:
        """The 1 x 3 x H x W input this model gets for ``rgb`` (sidecar's size/mean/std):
        :func:`vinenav.cnn.preprocess.preprocess`, the one preprocessing."""
        return preprocess(rgb, self.input_size, self.sidecar.mean, self.sidecar.std)

    def logits(self, rgb: np.ndarray) -> np.ndarray:
        """The graph's raw output (3,) for one frame."""
        return self.logits_from_tensor(self.preprocess(rgb))[0]

    def logits_from_tensor(self, x: np.ndarray) -> np.ndarray:
        """Run the graph on a preprocessed N x 3 x H x W batch -> N x 3 float32."""
        return self._run(x)[0]

    def _run(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray | None]:
        """(N x 3 class output, N bearings or None) of one graph run."""
        names = [self._output_name] + ([self._bearing_name] if self._bearing_name else [])
        outs = self._session.run(names, {self._input_name: x.astype(self._input_dtype, copy=False)})
        classes = np.asarray(outs[0], dtype=np.float32).reshape(x.shape[0], -1)
        if self._bearing_name is None:
            return classes, None
        return classes, np.asarray(outs[1], dtype=np.float64).reshape(-1)

    def probabilities_from_logits(self, out: np.ndarray) -> np.ndarray:
        """Softmax of the logits divided by the sidecar's temperature (a probabilities
        graph's output as it is)."""
        out = np.asarray(out, dtype=np.float64)
        if self.sidecar.output == "probabilities":
            return out.astype(np.float32)
        out = out / self.sidecar.temperature
        z = np.exp(out - out.max(axis=-1, keepdims=True))
        return (z / z.sum(axis=-1, keepdims=True)).astype(np.float32)

    def predict_batch(self, rgbs: Sequence[np.ndarray]) -> np.ndarray:
        """Probabilities (N, 3) for several frames (one graph run per frame: batch-1 graphs)."""
        return (
            np.stack([self.predict(rgb) for rgb in rgbs]) if rgbs else np.zeros((0, 3), np.float32)
        )

    def __repr__(self) -> str:
        return (
            f"OnnxClassifier({str(self.path)!r}, precision={self.precision!r}, "
            f"input_size={self.input_size}, providers={self.providers})"
        )

    # -- checks ---------------------------------------------------------------
    def _check_sha256(self) -> None:
        expected = self.sidecar.sha256
        side = sidecar_path(self.path).name
        if not expected:
            log.warning(
                "%s: sidecar %s records no sha256 (a model exported before checksums); "
                "the file cannot be checked",
                self.path,
                side,
            )
            return
        actual = file_sha256(self.path)
        if actual != expected:
            raise ModelError(
                f"{self.path}: sha256 {actual[:16]}... does not match {expected[:16]}... in "
                f"sidecar {side}: the model file was changed or damaged after export"
            )

    def _check_output_kind(self, out: np.ndarray) -> None:
        """The sidecar's ``output`` against what the graph gives on the probe frame."""
        where = f"{self.path} (sidecar {sidecar_path(self.path).name})"
        values = ", ".join(f"{v:.4g}" for v in out)
        total = float(np.sum(out, dtype=np.float64))
        in_unit = bool(
            np.all(out >= -PROBABILITY_TOLERANCE) and np.all(out <= 1 + PROBABILITY_TOLERANCE)
        )
        if self.sidecar.output == "probabilities":
            if not (in_unit and abs(total - 1.0) <= PROBABILITY_TOLERANCE):
                raise ModelError(
                    f"{where}: output 'probabilities', but on a test frame the graph gives "
                    f"[{values}] (sum {total:.4g}), not probabilities: is it 'logits'?"
                )
        elif bool(np.all(out >= 0.0)) and abs(total - 1.0) <= 1e-4:
            # Softmax twice flattens every output towards 1/3: the CNN would never be confident.
            raise ModelError(
                f"{where}: output 'logits', but on a test frame the graph gives [{values}], "
                "which sum to 1: set output to 'probabilities'"
            )

    def _check_graph(self, in_shape: Sequence[Any], out_shape: Sequence[Any]) -> None:
        where = f"{self.path} (sidecar {sidecar_path(self.path).name})"
        if len(in_shape) != 4:
            raise ModelError(f"{where}: graph input must be N x 3 x H x W, got {list(in_shape)}")
        if isinstance(in_shape[1], int) and in_shape[1] != 3:
            raise ModelError(f"{where}: graph input has {in_shape[1]} channels, expected 3")
        h, w = self.input_size
        gh, gw = in_shape[2], in_shape[3]
        if (isinstance(gh, int) and gh != h) or (isinstance(gw, int) and gw != w):
            raise ModelError(
                f"{where}: input size mismatch: the graph takes {gh}x{gw}, the sidecar says {h}x{w}"
            )
        n = out_shape[-1] if len(out_shape) else None
        if isinstance(n, int) and n != len(LABELS):
            raise ModelError(
                f"{where}: class count mismatch: the graph outputs {n} classes, "
                f"the sidecar has {len(LABELS)} labels"
            )

    def _check_output(self, out: np.ndarray) -> None:
        if out.shape != (1, len(LABELS)):
            raise ModelError(
                f"{self.path}: class count mismatch: the graph outputs {out.shape[-1]} classes, "
                f"the sidecar has {len(LABELS)} labels"
            )
        if not np.all(np.isfinite(out)):
            raise ModelError(f"{self.path}: the graph outputs non-finite values")


@cache
def probe_frame() -> np.ndarray:
    """The start-up check's RGB frame: a synthetic view down a vineyard row (160 x 120, with
    sky, ground, canopy and texture), the same for every model."""
    from vinenav.core.camera import CameraConfig, scaled
    from vinenav.synthetic.scenes import RowScene, render

    _, rgb = render(RowScene(), scaled(CameraConfig().color, 160, 120), seed=0)
    rgb.setflags(write=False)
    return rgb


def onnx_logits(path: str | Path, x: np.ndarray, threads: int = 1) -> np.ndarray:
    """Raw outputs (N, K) of the graph at ``path`` for a preprocessed batch, on the CPU.

    For export checks, before a sidecar exists; runs one sample at a time so fixed
    batch-1 graphs work too.
    """
    import onnxruntime as ort

    path = Path(path)
    opts = ort.SessionOptions()
    opts.intra_op_num_threads = threads
    opts.inter_op_num_threads = 1
    opts.log_severity_level = 3
    try:
        sess = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
    except Exception as exc:  # noqa: BLE001 - ORT raises several private types
        raise ModelError(f"{path}: not a loadable ONNX model ({exc})") from exc
    inp = sess.get_inputs()[0]
    dtype = np.float16 if inp.type == "tensor(float16)" else np.float32
    rows = [
        np.asarray(sess.run(None, {inp.name: x[i : i + 1].astype(dtype)})[0], np.float32)
        for i in range(x.shape[0])
    ]
    return np.concatenate(rows).reshape(x.shape[0], -1)


#: The model names every command accepts besides a path (``vinenav.cnn.runtime.resolve_model``).
MODEL_NAMES = ("default", "none")


def resolve_model(spec: str | Path) -> Path | None:
    """The one reading of a model name: ``"default"`` -> the bundled ``default.onnx``,
    ``"none"`` (or "") -> None (no CNN), anything else -> that path, ``~`` expanded.

    Every command that takes a model (run, sim, replay, evaluate, explain, compare, bench)
    goes through here, so they all accept the same names.
    """
    text = str(spec).strip()
    if text.lower() in ("none", ""):
        return None
    if text.lower() == "default":
        if not DEFAULT_MODEL.is_file():
            raise ModelError(
                f"{DEFAULT_MODEL}: the bundled default model is missing "
                "(reinstall vinenav, or pass a model path or 'none')"
            )
        return DEFAULT_MODEL
    return Path(text).expanduser()


def load_classifier(
    spec: str | Path,
    providers: Sequence[str] = ("CPUExecutionProvider",),
    threads: int = 1,
    trt_cache_dir: str | Path | None = None,
) -> OnnxClassifier | None:
    """``"default"`` -> the bundled model, ``"none"`` (or "") -> no CNN backup, else a path
    (:func:`resolve_model`); run with ``providers`` on ``threads`` (:func:`resolve_providers`)."""
    path = resolve_model(spec)
    if path is None:
        return None
    if path.suffix.lower() != ".onnx":
        raise ModelError(f"{path}: expected an .onnx model file, 'default' or 'none'")
    return OnnxClassifier(path, providers, threads, trt_cache_dir)
