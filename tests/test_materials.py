"""The simulated material experiments and the repeated-split experiment.

Ground truth is what the lab knows: which target was under the sensor.
"""

import numpy as np
import pytest

from pdm2learn.classification import BOSSEnsemble
from pdm2learn.datasets import MATERIAL_SETS, make_materials
from pdm2learn.experiments import material_experiment, plot_material_confusion
from pdm2learn.simulation import MATERIALS, VirtualSensor

FAST = {"window_step": 24}  # a coarse window grid keeps the suite quick


@pytest.fixture(scope="module")
def daily():
    return make_materials("daily", n_per_class=12, random_state=0)


def test_make_materials_shapes_labels_and_reproducibility(daily):
    assert daily.waveforms.shape == (60, 468)
    assert list(daily.target_names) == list(MATERIAL_SETS["daily"])
    assert np.all(np.abs(daily.distance - 10.0) <= 0.25)
    again = make_materials("daily", n_per_class=12, random_state=0)
    np.testing.assert_array_equal(again.waveforms, daily.waveforms)
    with pytest.raises(ValueError, match="Unknown kind 'wood'; use one of daily"):
        make_materials("wood")


def test_digitiser_clips_and_quantises(daily):
    lsb = 2.0 / 2**12
    np.testing.assert_allclose(daily.waveforms / lsb, np.round(daily.waveforms / lsb))
    assert daily.waveforms.max() <= 1.0 and daily.waveforms.min() >= -1.0
    # Black rubber's OA is ~100x aluminium's: with one gain for the experiment it
    # is the one that clips.
    clipped = set(daily.target[daily.clipped])
    assert clipped == {"black_rubber"}, clipped


def test_default_sensor_is_unchanged_by_the_digitiser_parameters():
    a = VirtualSensor().acquire([10.0], random_state=3)
    b = VirtualSensor(gain=1.0, adc_full_scale=None).acquire([10.0], random_state=3)
    np.testing.assert_array_equal(a, b)


def test_thin_sheet_oa_is_stronger_and_tilted():
    # Thermal diffusion length of aluminium at 532 kHz ≈ 7.6 µm: a 2 µm sheet
    # cannot pass the heat on, a 635 µm one is a block thermally.
    f = np.array([80e3, 532e3])
    thin, thick = MATERIALS["aluminium_2um"], MATERIALS["aluminium_635um"]
    block = MATERIALS["aluminium_block"]
    assert thin.optoacoustic_strength() > 2 * block.optoacoustic_strength()
    assert thick.optoacoustic_strength() == pytest.approx(block.optoacoustic_strength())
    assert abs(thin.optoacoustic_shape(f)[0]) > 2
    np.testing.assert_allclose(abs(block.optoacoustic_shape(f)), 1.0)


def test_daily_experiment_separates_the_targets(daily):
    result = material_experiment(
        daily.waveforms, daily.target, n_trials=3,
        classifier=BOSSEnsemble(random_state=0, **FAST), random_state=0,
    )  # fmt: skip
    assert result.confusion.shape == (5, 5)
    np.testing.assert_allclose(result.confusion.sum(axis=1), 1.0)
    assert result.accuracies.shape == (3,)
    assert result.accuracy >= 0.95, result.accuracy
    display = plot_material_confusion(result)
    assert display.ax_.get_title().startswith("accuracy")


def test_transparent_solids_are_hard_to_tell_apart():
    # Clear glass and acrylic: no OA, |R| ≈ 1; the dark porous targets are easy.
    names = ["glass", "clear_acrylic", "fabric", "black_foam"]
    data = make_materials("challenging", n_per_class=12, random_state=1)
    keep = np.isin(data.target, names)
    result = material_experiment(
        data.waveforms[keep], data.target[keep], n_trials=3,
        classifier=BOSSEnsemble(random_state=0, **FAST), random_state=0,
    )  # fmt: skip
    labels = list(result.labels)
    diagonal = dict(zip(labels, np.diag(result.confusion), strict=True))
    assert diagonal["fabric"] == diagonal["black_foam"] == 1.0
    assert diagonal["glass"] < 0.9 and diagonal["clear_acrylic"] < 0.9


def test_experiment_errors():
    with pytest.raises(ValueError, match="X has 3 records but y has 2 labels"):
        material_experiment(np.zeros((3, 20)), [0, 1])


def test_classify_subcommand(tmp_path, capsys):
    from pdm2learn.cli import main

    png = tmp_path / "confusion.png"
    assert main(["classify", "--virtual", "--kind", "daily", "--n-per-class", "4",
                 "--trials", "1", "--figure", str(png)]) == 0  # fmt: skip
    out = capsys.readouterr().out
    assert "accuracy" in out and "black_rubber" in out
    assert png.stat().st_size > 0
