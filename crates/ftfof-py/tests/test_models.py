"""Models: a PyTorch-written GRU loads and predicts what PyTorch computed; training on arrays
writes the files `ftfof train` writes, and they load back."""

import json
import pathlib
import shutil
import struct

import numpy as np
import pytest

import ftfof

# torch.nn.GRU(4 -> 16, batch_first=True) + Linear(16 -> 1), seeded, with its inputs x and the
# outputs y that PyTorch produced (dilate.md §5.2); the Rust golden test uses the same file.
TORCH_FIXTURE = (
    pathlib.Path(__file__).resolve().parents[2]
    / "ftfof-model" / "tests" / "fixtures" / "gru_torch_H16.safetensors"
)


def read_safetensors(path):
    """A minimal safetensors reader (header JSON + little-endian F32 data), independent of ftfof."""
    b = path.read_bytes()
    n = struct.unpack("<Q", b[:8])[0]
    header = json.loads(b[8:8 + n])
    out = {}
    for k, v in header.items():
        if k == "__metadata__":
            continue
        assert v["dtype"] == "F32"
        s, e = v["data_offsets"]
        out[k] = np.frombuffer(b[8 + n + s:8 + n + e], dtype="<f4").reshape(v["shape"])
    return out


def sidecar(input_size, hidden, target="detachment", features=None, n_steps=30):
    return {
        "format": "ftfof-model/1",
        "target": target,
        "input_size": input_size,
        "hidden_size": hidden,
        "input_features": features or [f"f{i}" for i in range(input_size)],
        "n_steps": n_steps,
        "normalisation": {
            "input_mean": [0.0] * input_size,
            "input_std": [1.0] * input_size,
            "output_mean": 0.0,
            "output_std": 1.0,
        },
        "loss": {"kind": "mse"},
        "training": None,
        "dataset_hash": None,
        "metrics": {},
    }


def test_a_pytorch_state_dict_predicts_what_pytorch_did(tmp_path):
    weights = tmp_path / "torch.safetensors"
    shutil.copy(TORCH_FIXTURE, weights)
    (tmp_path / "torch.json").write_text(json.dumps(sidecar(4, 16)))
    t = read_safetensors(TORCH_FIXTURE)
    m = ftfof.Model.load(weights)
    assert (m.input_size, m.hidden_size) == (4, 16)
    y = m.predict(np.ascontiguousarray(t["x"]))
    assert y.shape == (3, 30) and y.dtype == np.float32
    err = np.max(np.abs(y - t["y"][..., 0]))
    assert err < 1e-6, err
    # Threads split the batch; the numbers do not change.
    assert np.array_equal(m.predict(t["x"], threads=2), y)
    # A sidecar's normalisation is applied inside predict: y = std * model((x - mean) / sd) + mean.
    s = sidecar(4, 16)
    s["normalisation"] = {"input_mean": [0.1, -0.2, 0.3, 0.0], "input_std": [2.0, 0.5, 1.0, 4.0],
                          "output_mean": 1.5, "output_std": 3.0}
    (tmp_path / "torch.json").write_text(json.dumps(s))
    m2 = ftfof.Model.load(weights)
    mean = np.array([0.1, -0.2, 0.3, 0.0], np.float32)
    sd = np.array([2.0, 0.5, 1.0, 4.0], np.float32)
    y2 = m2.predict(t["x"] * sd + mean)
    assert np.max(np.abs(y2 - (3.0 * t["y"][..., 0] + 1.5))) < 1e-5


def test_model_file_errors_name_the_file_and_tensor(tmp_path):
    weights = tmp_path / "m.safetensors"
    shutil.copy(TORCH_FIXTURE, weights)
    with pytest.raises(ftfof.ModelError, match="m.json"):
        ftfof.Model.load(weights)  # no sidecar
    (tmp_path / "m.json").write_text(json.dumps(sidecar(5, 16)))
    with pytest.raises(ftfof.ModelError, match="input_size 5"):
        ftfof.Model.load(weights)
    (tmp_path / "m.json").write_text(json.dumps(sidecar(4, 16)))
    with pytest.raises(ValueError, match=r"inputs must have shape \(B, T, 4\)"):
        ftfof.Model.load(weights).predict(np.zeros((2, 3, 5), np.float32))


def test_train_writes_the_cli_files_and_they_load(models_dir, dataset, m3f):
    for stem in ("fd", "fp"):
        assert (models_dir / f"{stem}.safetensors").exists()
        assert (models_dir / f"{stem}.json").exists()
        assert (models_dir / f"{stem}.loss.csv").read_text().count("\n") >= 2
    assert (models_dir / "training-curves.safetensors").exists()
    m = ftfof.Model.load(models_dir / "fd.safetensors")
    meta = m.manifest()
    # The data-set hash is SHA-256 of the inputs' then the targets' little-endian f32 bytes.
    import hashlib

    d = dataset["data"]
    want = hashlib.sha256(d["inputs"].astype("<f4").tobytes() + d["fd"].astype("<f4").tobytes())
    assert meta["dataset_hash"] == want.hexdigest()
    summary = json.loads((models_dir / "fd.train.json").read_text())
    assert summary["model"] == "fd.safetensors" and summary["dataset_hash"] == want.hexdigest()
    assert summary["train"] + summary["validation"] == summary["trials"] == len(d["ids"])
    assert meta["target"] == "detachment" and meta["input_features"] == ["x", "z", "vx", "vz", "phase"]
    assert meta["training"]["hidden_size"] == 8 and meta["n_steps"] == 100
    y = m.predict(dataset["data"]["inputs"][:3])
    assert y.shape == (3, 100) and np.all(np.isfinite(y))
    # The saved weights are also a PyTorch state dict under the documented names.
    names = set(read_safetensors(models_dir / "fd.safetensors"))
    assert {"gru.weight_ih_l0", "gru.weight_hh_l0", "gru.bias_ih_l0", "gru.bias_hh_l0",
            "head.weight", "head.bias"} <= names


def test_train_is_deterministic_and_checks_its_arguments(dataset, tmp_path):
    d = dataset["data"]
    kw = dict(loss="mse", hidden=4, epochs=2, patience=2, batch=8, seed=3)
    _, a = ftfof.train(d["inputs"], d["fd"], tmp_path / "a", **kw)
    _, b = ftfof.train(d["inputs"], d["fd"], tmp_path / "b", **kw)
    assert a["records"] == b["records"] and a["epochs"] == 2
    assert (tmp_path / "a" / "fd.safetensors").read_bytes() == (tmp_path / "b" / "fd.safetensors").read_bytes()
    with pytest.raises(ValueError, match=r"targets must have shape \(\d+, 100\)"):
        ftfof.train(d["inputs"], d["fd"][:, :50], tmp_path / "c", **kw)
    with pytest.raises(ValueError, match="loss must be"):
        ftfof.train(d["inputs"], d["fd"], tmp_path / "c", loss="l1")


def test_models_folder_loads_like_the_cli(models_dir, m3f, tmp_path):
    models = ftfof.Models.load(models_dir, m3f)
    assert models.members == 1 and models.has_training_curves
    # Every file read, in the CLI's order (its fingerprint of the models): the members, then
    # the training curves.
    assert [p.name for p in models.files] == [
        "fd.safetensors", "fp.safetensors", "training-curves.safetensors"]
    with pytest.raises(ftfof.ModelError, match="does not exist"):
        ftfof.Models.load(tmp_path / "nothing", m3f)
    # A model trained on another grid is refused with the library's message.
    q = ftfof.Profile.from_toml(m3f.source_text.replace("samples = 100", "samples = 50"), "q.toml")
    with pytest.raises(ftfof.ModelError, match="trained on 100 time steps"):
        ftfof.Models.load(models_dir, q)


def test_ctrl_c_during_training_raises_keyboard_interrupt(dataset, tmp_path):
    import signal
    import threading

    d = dataset["data"]
    # A SIGINT from another thread is what a Ctrl-C is: the trainer sees it after the epoch
    # it is in, writes the best model so far and stops.
    timer = threading.Timer(0.5, signal.raise_signal, args=(signal.SIGINT,))
    timer.start()
    try:
        with pytest.raises(KeyboardInterrupt, match="interrupted after epoch"):
            ftfof.train(d["inputs"], d["fd"], tmp_path, loss="mse", hidden=4, epochs=100000,
                        patience=100000, batch=8, curves=False)
    finally:
        timer.cancel()
    assert (tmp_path / "fd.safetensors").exists() and (tmp_path / "fd.loss.csv").exists()
