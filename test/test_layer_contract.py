"""The layers contract (pyproject.toml, checked by lint-imports) names every module and
subpackage of crane_dynamics, so that a new one cannot sit outside the layers."""

from __future__ import annotations

import re
import tomllib

from conftest import REPO

pytestmark = []


def _layered_modules() -> set[str]:
    config = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))
    layers = [c for c in config["tool"]["importlinter"]["contracts"] if c["type"] == "layers"]
    assert len(layers) == 1, "one layers contract"
    return {name.strip() for layer in layers[0]["layers"] for name in re.split(r"[|:]", layer)}


def test_the_layers_name_every_module_and_subpackage() -> None:
    package = REPO / "crane_dynamics"
    modules = {p.stem for p in package.glob("*.py") if p.name != "__init__.py"}
    modules |= {p.parent.name for p in package.glob("*/__init__.py")}
    assert modules, "no module found"
    missing = {f"crane_dynamics.{m}" for m in modules} - _layered_modules()
    assert not missing, f"not in the layers contract (pyproject.toml): {sorted(missing)}"
