"""A trial's settled state rendered from its record alone."""

from __future__ import annotations

import numpy as np
import pytest

from rndf.errors import RndfError
from rndf.sim.snapshot import render_trial
from tests.conftest import compose_config


def test_a_trial_renders_from_its_record_and_a_bad_run_dir_is_a_clear_error(tmp_path, objects_dir):
    from PIL import Image

    from rndf.evaluation.runner import evaluate

    out = tmp_path / "run"
    evaluate(compose_config("evaluate", ["task=bowl_on_mug", f"objects_dir={objects_dir}", "method=oracle",
                                         f"eval.out_dir={out}", "eval.n_trials=1"]))
    png = render_trial(out, 0, tmp_path / "trial.png", size=(160, 120))
    image = np.asarray(Image.open(png))
    assert image.shape == (120, 160, 3)
    # the red child and the blue-grey parent are both in view
    rgb = image.astype(int)
    red, blue = (rgb[..., 0] > rgb[..., 1] + 60), (rgb[..., 2] > rgb[..., 0] + 15)
    assert red.sum() > 20 and blue.sum() > 20
    with pytest.raises(RndfError, match="not an evaluation run dir"):
        render_trial(tmp_path, 0, tmp_path / "x.png")
    with pytest.raises(RndfError, match="trial 5 has no settled state"):
        render_trial(out, 5, tmp_path / "x.png")
