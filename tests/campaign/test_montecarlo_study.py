"""What a Monte-Carlo study declares itself from: its lightest plant, its tunings' hooks and its text."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np

from armtune.campaign.montecarlo import MonteCarloProgress, draws_text, lightest_plant, tuning_options
from armtune.experiments.montecarlo_v2 import MonteCarloV2Config

CFG = MonteCarloV2Config(motion={"kind": "sinusoid", "duration": 0.5, "amplitude": 0.2, "frequency": 1.0})


def test_the_lightest_plant_scales_every_mass_and_takes_the_top_friction_factor():
    nominal, _ = CFG.build_models()
    base = lightest_plant(CFG, nominal)
    top = lightest_plant(CFG, nominal, friction_scale=1.5)
    spread = CFG.montecarlo.mass_spread
    np.testing.assert_allclose(base.masses, (1 - spread) * np.asarray(nominal.masses), rtol=1e-15)
    np.testing.assert_array_equal(base.viscous, np.full(nominal.n, CFG.plant.viscous))
    np.testing.assert_array_equal(top.viscous, 1.5 * np.full(nominal.n, CFG.plant.viscous))
    np.testing.assert_array_equal(top.coulomb, 1.5 * np.full(nominal.n, CFG.plant.coulomb))
    np.testing.assert_array_equal(top.masses, base.masses)


def test_a_tuning_announces_its_stage_reports_each_iteration_and_resumes_only_from_a_checkpoint(tmp_path):
    seen: list[MonteCarloProgress] = []
    ckpt = tmp_path / "tuning.json"
    opts = tuning_options(ckpt, True, seen.append, "tuning best fixed PD", 7)
    assert seen == [MonteCarloProgress("tuning best fixed PD", 0, 7)]
    assert opts["checkpoint"] == ckpt and opts["resume"] is False
    opts["callback"](SimpleNamespace(iteration=3, f=np.float64(2.5)))
    assert seen[-1] == MonteCarloProgress("tuning best fixed PD", 3, 7, 2.5)
    ckpt.write_text("{}")
    assert tuning_options(ckpt, True, seen.append, "t", 1)["resume"] is True
    assert tuning_options(ckpt, False, seen.append, "t", 1)["resume"] is False


def test_the_draws_sentence_names_the_preset_spread_seeding_motion_and_step():
    cfg = CFG.override({"montecarlo": {"draws": 40, "seed": 9, "mass_spread": 0.2}})
    assert draws_text(cfg, plant=" (P)", drawn="; R") == (
        f"Each draw: a '{cfg.disturbance.preset}' disturbance realisation and a plant with every link mass "
        "times a factor uniform in 1 +- 0.2 (P), seeded by SeedSequence(9).spawn(40)[k]; R. Motion: "
        f"{cfg.motion.fields_text()}; {cfg.simulation.integrator} at {cfg.simulation.dt * 1e3:g} ms"
    )
