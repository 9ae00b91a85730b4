"""mocon.prior.train: KL pre-training and the two-branch stage, resumable with the same curve."""

import copy
import shutil

import numpy as np
import pytest

from mocon.errors import MoconError
from mocon.prior.dataset import prior_config, write_dataset
from mocon.prior.networks import Prior
from mocon.prior.train import dataset_lead, read_log, train


@pytest.fixture(scope="module")
def data_dir(tmp_path_factory):
    ds = copy.deepcopy(prior_config()["dataset"])
    ds["cmaes"]["generations"] = 2
    ds["shard_size"] = 12
    out = tmp_path_factory.mktemp("prior_data")
    write_dataset(["walk", "run"], out, pairs=24, seed=0, settings=ds, progress=False)
    return out


SMALL = {"batch_size": 8, "val_fraction": 0.2, "decoder_warmup_epochs": 1}  # epoch 2 trains both


def _curve(rows):
    return [[r[c] for c in ("loss", "kl", "sim", "rec", "val_kl")] for r in rows]


@pytest.mark.parametrize("stage", ["kl", "two-branch"])
def test_resume_gives_the_same_curve(data_dir, tmp_path, stage):
    a, b = tmp_path / "a", tmp_path / "b"
    if stage == "two-branch":  # both start from the same kl weights
        train(data_dir, a, stage="kl", epochs=1, settings=SMALL, progress=False)
        b.mkdir()
        shutil.copyfile(a / "prior_kl.pt", b / "prior_kl.pt")
    straight = train(data_dir, a, stage=stage, epochs=2, settings=SMALL, progress=False)
    train(data_dir, b, stage=stage, epochs=1, settings=SMALL, progress=False)
    resumed = train(data_dir, b, stage=stage, epochs=2, resume=True, settings=SMALL, progress=False)
    assert len(resumed["rows"]) == 2
    assert _curve(straight["rows"]) == _curve(resumed["rows"])
    assert read_log(a / f"log_{stage}.csv") == read_log(b / f"log_{stage}.csv")
    pa, pb = Prior.load(a / "prior.pt"), Prior.load(b / "prior.pt")
    for (ka, va), (_, vb) in zip(pa.state_dict().items(), pb.state_dict().items(), strict=True):
        assert np.array_equal(va.numpy(), vb.numpy()), ka
    if stage == "two-branch":
        assert all(r["sim"] > 0 and r["rec"] > 0 for r in straight["rows"])
    assert all(r["reg"] > 0 for r in straight["rows"])  # L_reg = lambda ||phi||^2 is in the loss
    assert pa.extra["target_lead"] == dataset_lead(data_dir) > 0  # the sampler shifts by it


def test_kl_decreases(data_dir, tmp_path):
    r = train(data_dir, tmp_path, stage="kl", epochs=3, settings=SMALL, progress=False)
    assert r["rows"][-1]["kl"] < r["rows"][0]["kl"]


def test_errors(data_dir, tmp_path):
    with pytest.raises(MoconError, match="run the kl stage"):
        train(data_dir, tmp_path, stage="two-branch", epochs=1, settings=SMALL, progress=False)
    with pytest.raises(MoconError, match="no checkpoint"):
        train(data_dir, tmp_path, stage="kl", epochs=1, resume=True, settings=SMALL, progress=False)
    with pytest.raises(MoconError, match="unknown stage"):
        train(data_dir, tmp_path, stage="x", progress=False)


def test_decoder_warm_up_leaves_the_encoder_weights_alone(data_dir, tmp_path):
    """During the warm-up only the decoder learns (L_sim); L_reg must not move the frozen encoder
    (Adam would make a lone decay gradient a full lr-sized step)."""
    train(data_dir, tmp_path, stage="kl", epochs=1, settings=SMALL, progress=False)
    kl = Prior.load(tmp_path / "prior_kl.pt")
    train(data_dir, tmp_path, stage="two-branch", epochs=1, settings=SMALL, progress=False)  # warm-up only
    tb = Prior.load(tmp_path / "prior_two-branch.pt")
    enc_kl, enc_tb = dict(kl.encoder.named_parameters()), dict(tb.encoder.named_parameters())
    for name, p in enc_kl.items():
        assert np.array_equal(p.detach().numpy(), enc_tb[name].detach().numpy()), name
    dec_kl, dec_tb = dict(kl.decoder.named_parameters()), dict(tb.decoder.named_parameters())
    assert any(not np.array_equal(p.detach().numpy(), dec_tb[n].detach().numpy()) for n, p in dec_kl.items())
