import pytest

from mocon import config
from mocon.errors import MoconError


@pytest.fixture
def overlay(tmp_path, monkeypatch):
    """Write an overlay file, point MOCON_CONFIG at it; the caches are cleared before and after."""

    def use(text: str):
        path = tmp_path / "overlay.yaml"
        path.write_text(text)
        monkeypatch.setenv(config.OVERLAY_ENV, str(path))
        config.load.cache_clear()
        config._overlay.cache_clear()

    yield use
    monkeypatch.delenv(config.OVERLAY_ENV, raising=False)
    config.load.cache_clear()
    config._overlay.cache_clear()


def test_overlay_merges_nested_values_over_the_shipped_config(overlay):
    shipped = config.load("control")
    overlay("control: {weights: {root_rot: 5.5}, samplers: {uniform: {scale: 0.25}}}")
    c = config.load("control")
    assert c["weights"]["root_rot"] == 5.5 and c["samplers"]["uniform"]["scale"] == 0.25
    assert c["weights"]["tra_joints"] == shipped["weights"]["tra_joints"]  # the rest is kept


def test_overlay_rejects_unknown_keys_and_names(overlay):
    overlay("control: {weights: {no_such_term: 1.0}}")
    with pytest.raises(MoconError, match="no_such_term"):
        config.load("control")
    overlay("nonsense: {a: 1}")
    with pytest.raises(MoconError, match="nonsense"):
        config.load("control")
