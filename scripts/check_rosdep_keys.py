"""Resolve every dependency key of package.xml against a rosdistro checkout, as rosdep would.

    python scripts/check_rosdep_keys.py ROSDISTRO_CHECKOUT [--distro jazzy]

A key resolves if it is a package released in ``<distro>/distribution.yaml`` (installed as
``ros-<distro>-<name>``), or a key of ``rosdep/base.yaml``, ``python.yaml`` or ``ruby.yaml``
whose entry for the OS and codename is not null (an apt package list, or a ``pip`` or
``apt`` installer's packages). It checks every release platform of the distribution on Ubuntu
and Debian (Jazzy: Ubuntu Noble, Debian Bookworm). It prints one line per key and OS, and
exits 1 if any key does not resolve. For checks by hand (it needs a rosdistro checkout, which
CI does not have); ``test/test_dependencies.py`` runs it when ``CRANE_ROSDISTRO`` names one.
"""

from __future__ import annotations

import argparse
import sys
import xml.etree.ElementTree as ET
from pathlib import Path
from typing import Any

import yaml

DEPENDENCY_TAGS = (
    "depend",
    "build_depend",
    "buildtool_depend",
    "exec_depend",
    "test_depend",
    "build_export_depend",
)
RULE_FILES = ("base.yaml", "python.yaml", "ruby.yaml")


def package_keys(package_xml: Path) -> list[str]:
    """Every dependency key of ``package_xml``, in file order, without repeats."""
    root = ET.parse(package_xml).getroot()
    keys: list[str] = []
    for tag in DEPENDENCY_TAGS:
        for element in root.iter(tag):
            key = (element.text or "").strip()
            if key and key not in keys:
                keys.append(key)
    return keys


def _packages(rule: Any) -> list[str] | None:
    """The packages a rule installs (None: no rule for this OS and codename)."""
    if rule is None:
        return None
    if isinstance(rule, list):
        return [str(p) for p in rule]
    if isinstance(rule, dict):
        for installer in ("apt", "pip"):
            if installer in rule:
                inner = rule[installer]
                packages = inner.get("packages") if isinstance(inner, dict) else inner
                return None if packages is None else [f"{installer}:{p}" for p in packages]
        if "packages" in rule:
            return _packages(rule["packages"])
    return None


def resolve(rules: dict[str, Any], key: str, os_name: str, codename: str) -> list[str] | None:
    """What rosdep installs for ``key`` on ``os_name`` ``codename`` (None: no definition)."""
    entry = rules.get(key)
    if not isinstance(entry, dict) or os_name not in entry:
        return None
    by_os = entry[os_name]
    if isinstance(by_os, dict) and not ({"apt", "pip", "packages"} & set(by_os)):
        # Codename-keyed: the codename's own rule, else the wildcard's.
        if codename in by_os:
            return _packages(by_os[codename])
        return _packages(by_os.get("*"))
    return _packages(by_os)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("rosdistro", type=Path, help="a checkout of github.com/ros/rosdistro")
    parser.add_argument("--distro", default="jazzy")
    parser.add_argument(
        "--package-xml", type=Path, default=Path(__file__).resolve().parent.parent / "package.xml"
    )
    args = parser.parse_args(argv)
    distribution = yaml.safe_load((args.rosdistro / args.distro / "distribution.yaml").read_text())
    released = {
        name
        for repository in distribution["repositories"].values()
        for name in (repository.get("release", {}).get("packages") or [])
    } | {
        name
        for name, repository in distribution["repositories"].items()
        if "release" in repository and not repository["release"].get("packages")
    }
    rules: dict[str, Any] = {}
    for name in RULE_FILES:
        rules.update(yaml.safe_load((args.rosdistro / "rosdep" / name).read_text()))
    platforms = [
        (os_name, codename)
        for os_name in ("ubuntu", "debian")
        for codename in distribution["release_platforms"].get(os_name, [])
    ]
    failed = 0
    for key in package_keys(args.package_xml):
        for os_name, codename in platforms:
            if key in released:
                how = f"ros-{args.distro}-{key.replace('_', '-')}"
            else:
                packages = resolve(rules, key, os_name, codename)
                if packages is None:
                    failed += 1
                    print(f"{key}: no rosdep definition for {os_name} {codename}")
                    continue
                how = " ".join(packages)
            print(f"{key}: {os_name} {codename}: {how}")
    print(f"{failed} unresolved" if failed else "every key resolves")
    return 1 if failed else 0


if __name__ == "__main__":
    sys.exit(main())
