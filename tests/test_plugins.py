"""Registries for people: plugins loaded by the command line, re-registration from a
notebook, and a resolver override that drops the scenario's resolver parameters."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pytest

from puma_redundancy.app.scenarios import resolve_params
from puma_redundancy.registry import Registry

SCRIPT = Path(__file__).resolve().parents[1] / "scripts" / "run_scenario.py"

PLUGIN = '''
from puma_redundancy.numerics.linalg import closest_solution
from puma_redundancy.resolvers import Resolver, ResolverOutput, register_resolver


@register_resolver("plugin_pinv")
class PluginPinv(Resolver):
    """The pseudo-inverse, written by a user."""

    def solve(self, kin, task):
        return ResolverOutput(closest_solution(kin.J, task.w - kin.dJdq))
'''


def _cli(*args, cwd):
    return subprocess.run([sys.executable, str(SCRIPT), *args], cwd=cwd, capture_output=True, text=True,
                          timeout=120)


@pytest.mark.parametrize("spec", ["userplugin", "userplugin.py"])
def test_a_plugin_resolver_runs_from_the_command_line(tmp_path, spec):
    (tmp_path / "userplugin.py").write_text(PLUGIN)
    r = _cli("pinv", "--plugin", spec, "--set", "resolver=plugin_pinv", "--set", "sim.duration=0.3",
             "--no-plots", cwd=tmp_path)
    assert r.returncode == 0, r.stderr
    assert "resolver   plugin_pinv {}" in r.stdout and "status     ok" in r.stdout
    tracking = next(line for line in r.stdout.splitlines() if line.startswith("tracking"))
    assert float(tracking.split()[3]) < 0.1  # max |e| [mm]: the plugin's law really tracks


@pytest.mark.parametrize("spec, message", [
    ("no_such_plugin_module", "--plugin no_such_plugin_module failed to import: ModuleNotFoundError"),
    ("missing.py", "--plugin missing.py: no such file"),
])
def test_a_plugin_that_does_not_import_exits_2_in_one_line(tmp_path, spec, message):
    r = _cli("pinv", "--plugin", spec, cwd=tmp_path)
    assert r.returncode == 2 and r.stdout == ""
    assert r.stderr.splitlines() == [f"error: {r.stderr.strip()[len('error: '):]}"]
    assert message in r.stderr
    assert not (tmp_path / "out").exists()


def test_registering_the_same_definition_again_replaces_it():
    reg = Registry("thing")

    def make():  # a notebook cell run twice defines the same function again
        def thing():
            return 1
        return thing

    reg.register("a")(make())
    reg.register("a")(make())  # no error
    assert reg.get("a")() == 1


def test_registering_another_definition_needs_replace():
    reg = Registry("thing")
    reg.register("a")(lambda: 1)

    def other():
        return 2

    with pytest.raises(ValueError, match="'a' is already registered by .*; pass replace=True"):
        reg.register("a")(other)
    reg.register("a", replace=True)(other)
    assert reg.get("a")() == 2 and other.registered_name == "a"


def test_switching_the_resolver_drops_the_scenario_resolver_parameters():
    own = resolve_params("obstacle_pseudo")
    assert own["resolver_params"]["safety_distance"] == 0.04
    switched = resolve_params("obstacle_pseudo", ["resolver=pinv"])
    assert switched["resolver"] == "pinv" and switched["resolver_params"] == {}
    given = resolve_params("obstacle_pseudo", ["resolver=pinv", "resolver_params.alpha=-1.0"])
    assert given["resolver_params"] == {"alpha": -1.0}
    same = resolve_params("obstacle_pseudo", ["resolver=obstacle_gradient_projection"])
    assert same["resolver_params"] == own["resolver_params"]  # the same resolver keeps them
