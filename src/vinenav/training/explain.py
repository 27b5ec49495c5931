"""Explainability, like the paper's figures: Grad-CAM (``pytorch_grad_cam``) on the last
convolutional stage and feature maps at three depths (after the first convolution,
midway, before pooling), written as PNGs."""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import torch

from vinenav.cnn.preprocess import preprocess, resize_rgb
from vinenav.training.data import read_rgb
from vinenav.training.models import Checkpoint, feature_layers


def _input(ck: Checkpoint, rgb: np.ndarray) -> torch.Tensor:
    return torch.from_numpy(preprocess(rgb, ck.input_size, ck.mean, ck.std))


def gradcam(ck: Checkpoint, rgb: np.ndarray, target: int | None = None) -> tuple[np.ndarray, int]:
    """The Grad-CAM heat map (H x W in [0, 1] at the input size) and the class it explains
    (the predicted one unless ``target`` is given)."""
    from pytorch_grad_cam import GradCAM
    from pytorch_grad_cam.utils.model_targets import ClassifierOutputTarget

    model = ck.model.eval()
    x = _input(ck, rgb)
    if target is None:
        with torch.no_grad():
            target = int(model(x).argmax(1))
    layer = feature_layers(model)["last"]
    with GradCAM(model=model, target_layers=[layer]) as cam:
        heat = cam(input_tensor=x, targets=[ClassifierOutputTarget(target)])[0]
    return np.asarray(heat, dtype=np.float32), target


def feature_maps(ck: Checkpoint, rgb: np.ndarray) -> dict[str, np.ndarray]:
    """C x h x w activations at the three depths of :func:`feature_layers`."""
    model = ck.model.eval()
    maps: dict[str, np.ndarray] = {}
    hooks = []
    for name, module in feature_layers(model).items():

        def hook(_m: Any, _i: Any, out: torch.Tensor, name: str = name) -> None:
            maps[name] = out[0].detach().float().numpy()

        hooks.append(module.register_forward_hook(hook))
    try:
        with torch.no_grad():
            model(_input(ck, rgb))
    finally:
        for h in hooks:
            h.remove()
    return maps


def output_paths(image: str | Path, out: str | Path) -> tuple[Path, Path]:
    """The Grad-CAM and feature-map PNGs :func:`explain_image` writes for ``image``."""
    stem = f"{Path(image).parent.name}_{Path(image).stem}"
    return Path(out) / f"{stem}_gradcam.png", Path(out) / f"{stem}_features.png"


def explain_image(
    ck: Checkpoint, image: str | Path, out: str | Path, channels: int = 8
) -> list[Path]:
    """Grad-CAM for every class and feature maps of one image; returns the PNGs written."""
    from vinenav.viz.explain import plot_feature_maps
    from vinenav.viz.figure import figure

    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    rgb = read_rgb(image)
    shown = resize_rgb(rgb, ck.input_size)
    with torch.no_grad():
        probs = torch.softmax(ck.model.eval()(_input(ck, rgb)), 1)[0].numpy()
    stem = f"{Path(image).parent.name}_{Path(image).stem}"
    cam_path, fm_path = output_paths(image, out)
    panels = 1 + len(ck.labels)
    with figure(cam_path, 1, panels, figsize=(3.2 * panels, 3), dpi=100) as (_, axes):
        axes[0].imshow(shown)
        axes[0].set_title(f"{stem}\npredicted {ck.labels[int(probs.argmax())]}", fontsize=9)
        for k, label in enumerate(ck.labels):
            heat, _ = gradcam(ck, rgb, k)
            axes[k + 1].imshow(shown)
            axes[k + 1].imshow(heat, cmap="jet", alpha=0.45, vmin=0, vmax=1)
            axes[k + 1].set_title(f"Grad-CAM '{label}' (p={probs[k]:.2f})", fontsize=9)
        for ax in axes:
            ax.axis("off")

    plot_feature_maps(feature_maps(ck, rgb), fm_path, channels)
    return [cam_path, fm_path]
