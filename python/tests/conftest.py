"""Shared fixtures: the `dynamac` binary and a model trained by it."""

import os
import subprocess
from pathlib import Path

import pytest


def dynamac_bin() -> Path | None:
    """`$DYNAMAC_BIN`, else the workspace's dev build."""
    if os.environ.get("DYNAMAC_BIN"):
        return Path(os.environ["DYNAMAC_BIN"])
    target = os.environ.get("CARGO_TARGET_DIR", str(Path.home() / ".cache/dynamac-target"))
    p = Path(target) / "debug" / "dynamac"
    return p if p.exists() else None


@pytest.fixture(scope="session")
def binary() -> Path:
    b = dynamac_bin()
    if b is None:
        pytest.skip("no dynamac binary: build the workspace or set DYNAMAC_BIN")
    return b


@pytest.fixture(scope="session")
def handover_model(binary, tmp_path_factory) -> Path:
    """A model of DynaBench's handover, trained by `dynamac demo` on 5 scripted demos."""
    out = tmp_path_factory.mktemp("demo")
    subprocess.run(
        [str(binary), "demo", "--demos", "5", "--episodes", "1", "--out", str(out / "run")],
        check=True,
        capture_output=True,
    )
    model = out / "run" / "dataset" / "models" / "handover.dynamac.json"
    assert model.exists()
    return model


@pytest.fixture(scope="session")
def static_frames_model(binary, handover_model, tmp_path_factory) -> Path:
    """Static frames (vanilla MiDiGaP) trained by `dynamac train` on the same dataset: it
    fails the moving scenes, so failures and their reasons are compared too."""
    out = tmp_path_factory.mktemp("static") / "static.dynamac.json"
    dataset = handover_model.parent.parent
    subprocess.run(
        [str(binary), "train", str(dataset), "--method", "static_frames", "-o", str(out)],
        check=True,
        capture_output=True,
    )
    return out
