"""Release checkpoints round-trip, carry their provenance, and refuse the wrong or broken file."""

from __future__ import annotations

import pytest
import torch

from rndf.errors import RndfError
from rndf.models import NDF, NDFConfig, load_ndf, save_ndf

CFG = NDFConfig(encoder_width=16, latent_dim=32, decoder_width=32, n_blocks=2, knn=8)


def _saved(tmp_path):
    torch.manual_seed(0)
    ndf = NDF(CFG, "mug")
    path = tmp_path / "ndf_mug.ckpt"
    save_ndf(path, ndf, {"seed": 0, "model": CFG.to_dict()}, "abc123", {"git_rev": "deadbeef"})
    return ndf, path


def test_round_trip_gives_the_same_outputs(tmp_path):
    ndf, path = _saved(tmp_path)
    loaded = load_ndf(path, category="mug")
    assert not loaded.training and loaded.category == "mug"
    P, X = torch.randn(2, 64, 3) * 0.05, torch.randn(2, 10, 3) * 0.05
    assert torch.allclose(ndf.eval().descriptors(P, X), loaded.descriptors(P, X))
    assert loaded.metadata["data_manifest_sha256"] == "abc123"
    assert loaded.metadata["provenance"]["git_rev"] == "deadbeef"
    assert loaded.metadata["config"]["seed"] == 0


def test_wrong_category_missing_and_corrupt_files_are_clear_errors(tmp_path):
    _, path = _saved(tmp_path)
    with pytest.raises(RndfError, match="NDF for 'mug', not 'bowl'"):
        load_ndf(path, category="bowl")
    with pytest.raises(RndfError, match="does not exist"):
        load_ndf(tmp_path / "nope.ckpt")
    broken = tmp_path / "broken.ckpt"
    broken.write_bytes(path.read_bytes()[:1000])
    with pytest.raises(RndfError, match="corrupt"):
        load_ndf(broken)
    other = tmp_path / "other.ckpt"
    torch.save({"weights": torch.zeros(3)}, other)
    with pytest.raises(RndfError, match="not an rndf NDF checkpoint"):
        load_ndf(other)


def test_loading_never_unpickles_code(tmp_path):
    class Evil:
        def __reduce__(self):
            return (print, ("side effect",))

    path = tmp_path / "evil.ckpt"
    torch.save({"format": "rndf-ndf/1", "x": Evil()}, path)
    with pytest.raises(RndfError, match="corrupt or not an rndf checkpoint"):
        load_ndf(path)
