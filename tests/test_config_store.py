"""The settings dataclasses are the configs' schemas: one default per setting, unknown keys refused."""

from __future__ import annotations

import pytest
from hydra.errors import ConfigCompositionException
from omegaconf.errors import ConfigKeyError

from rndf.config_store import SCHEMAS, schema, settings_of, to_plain
from rndf.errors import RndfError
from rndf.settings import Dof, LocalizeSettings, PatchMatchSettings, RefineSettings
from tests.conftest import compose_config


def test_a_node_holds_its_dataclasss_defaults_and_the_yaml_sets_only_what_differs():
    cfg = compose_config("evaluate", ["task=bowl_on_mug", "method=rndf_ebm"])
    localize = settings_of("localize", cfg.eval.localize)
    assert isinstance(localize, LocalizeSettings)
    assert localize.n_iters == 20 and localize.lr == LocalizeSettings().lr      # frames.yaml / the dataclass
    refine = settings_of("refine", cfg.eval.refine)
    assert refine.dof == Dof.rotation and refine.gain_scale == 0.25            # conf/refine/bowl_on_mug.yaml, evaluate.yaml
    assert refine.steps == RefineSettings().steps
    assert settings_of("patch_match", cfg.eval.patch_match) == PatchMatchSettings()
    assert to_plain(cfg.eval.refine)["dof"] == "rotation"                      # enums stored as strings


def test_an_unknown_key_or_choice_fails_the_composition():
    with pytest.raises((ConfigCompositionException, ConfigKeyError)):
        compose_config("evaluate", ["eval.clearance.max_psh=0.01"])
    with pytest.raises(ConfigCompositionException):
        compose_config("evaluate", ["eval.local_registration.dof=affine"])
    with pytest.raises(RndfError, match="refine settings"):
        settings_of("refine", {"gain": 2.0})


def test_settings_build_from_a_plain_copy_as_the_evaluation_workers_get_it():
    cfg = compose_config("evaluate", ["task=mug_on_rack"])
    plain = to_plain(cfg)
    assert settings_of("local_registration", plain["eval"]["local_registration"]) == \
        settings_of("local_registration", cfg.eval.local_registration)
    assert all(isinstance(schema(name)(), schema(name)) for name in SCHEMAS)   # every field has a default
