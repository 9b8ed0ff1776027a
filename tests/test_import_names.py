"""Import names (README, "Import names"): the folders baselines/ and train/ are installed as wmr_baselines and
wmr_train, which a user's own ``train.py`` or ``baselines`` package cannot shadow; the old names fail naming
the new ones, and names written before the rename (cards, YAML files) still resolve."""

import subprocess
import sys
from pathlib import Path

import pytest

from wmr_train.card import current_name

ROOT = Path(__file__).resolve().parents[1]


def _python(code: str, cwd: Path) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", code], cwd=cwd, capture_output=True, text=True, timeout=300)


def test_a_users_own_train_and_baselines_modules_do_not_shadow_the_package(tmp_path):
    (tmp_path / "train.py").write_text("raise SystemExit('the user train.py was imported')\n")
    (tmp_path / "baselines").mkdir()
    (tmp_path / "baselines" / "__init__.py").write_text("raise SystemExit('the user baselines was imported')\n")
    run = _python(
        "import gymnasium as gym, wmr_gym\n"
        "from wmr_baselines import make_agent\n"
        "env = gym.make('WMRSlip-v0', scenario='paper')\n"
        "agent = make_agent('ppo', env=env)\n"
        "obs, _ = env.reset(seed=0)\n"
        "action, _ = agent.predict(obs, deterministic=True)\n"
        "print(type(agent).__module__, action.shape)\n",
        tmp_path,
    )
    assert run.returncode == 0, run.stderr
    assert run.stdout.split() == ["wmr_train.agent", "(2,)"]


@pytest.mark.parametrize(("old", "new"), [("baselines", "wmr_baselines"), ("train.agent", "wmr_train")])
def test_the_old_names_from_a_checkout_fail_naming_the_new_ones(old, new):
    run = _python(f"import {old}", ROOT)
    assert run.returncode != 0
    assert "ImportError" in run.stderr and f"import {new}'" in run.stderr, run.stderr


def test_the_old_names_are_not_installed(tmp_path):
    run = _python("import importlib.util as u; print(u.find_spec('baselines'), u.find_spec('train'))", tmp_path)
    assert run.stdout.split() == ["None", "None"], run.stdout + run.stderr


def test_names_written_before_the_rename_resolve_to_the_installed_packages():
    from wmr_train.action_scaling import RescaledAction
    from wmr_train.card import ENV_WRAPPERS, known_class
    from wmr_train.hyperparams import _wrappers
    from wmr_train.importing import _zoo_action_scale
    from wmr_train.shaping import SurvivalBonus

    assert current_name("train.shaping.SurvivalBonus") == "wmr_train.shaping.SurvivalBonus"
    assert current_name("baselines.fsmc.FSMC") == "wmr_baselines.fsmc.FSMC"
    assert current_name("stable_baselines3.PPO") == "stable_baselines3.PPO"
    assert current_name("trainer.X") == "trainer.X"
    assert known_class("train.action_scaling.RescaledAction", ENV_WRAPPERS, "wrapper") is RescaledAction
    assert _wrappers([{"train.shaping.SurvivalBonus": {"bonus": 1.0}}]) == [(SurvivalBonus, {"bonus": 1.0})]
    old_run = [{"train.action_scaling.RescaledAction": {"max_speed": 2.0}}, "train.shaping.SurvivalBonus"]  # an rl-zoo3 config.yml
    assert _zoo_action_scale(old_run) == _zoo_action_scale([{"wmr_train.action_scaling.RescaledAction": {"max_speed": 2.0}}])
