"""The package works from a wheel installed in a fresh virtual environment."""

import os
import subprocess
import sys
import venv
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.slow
def test_wheel_in_a_fresh_venv_finds_grammars_and_specs(tmp_path):
    dist = tmp_path / "dist"
    subprocess.run(
        [sys.executable, "-m", "build", "--wheel", "--outdir", str(dist), str(ROOT)],
        check=True,
        capture_output=True,
    )
    (wheel,) = dist.glob("nmrl-*.whl")
    env_dir = tmp_path / "venv"
    venv.create(env_dir, with_pip=True)
    bindir = env_dir / ("Scripts" if os.name == "nt" else "bin")
    subprocess.run(
        [str(bindir / "python"), "-m", "pip", "install", "-q", str(wheel)],
        check=True,
        capture_output=True,
    )
    outside = tmp_path / "elsewhere"
    outside.mkdir()
    spec = outside / "mine.nmr"
    spec.write_text("alphabet propositions { p q }\nreward r = 2 ltlf { p U q }\n")
    env = {k: v for k, v in os.environ.items() if k not in ("PYTHONPATH", "VIRTUAL_ENV")}
    for args, expected in [
        (["compile", "bandit/reward1"], "6 states"),
        (["compile", "mine.nmr", "--format", "json"], '"language": "ltlf"'),
        (["compile", "specs", "--format", "summary"], "robot_world"),
    ]:
        proc = subprocess.run(
            [str(bindir / "nmrl"), *args], cwd=outside, capture_output=True, text=True, env=env
        )
        assert proc.returncode == 0, proc.stderr
        assert expected in proc.stdout
    proc = subprocess.run(
        [
            str(bindir / "python"),
            "-c",
            "import nmrl, nmrl._resources as r; print(r.data_dir('grammars'))",
        ],
        cwd=outside,
        capture_output=True,
        text=True,
        env=env,
    )
    assert "site-packages" in proc.stdout, proc.stdout + proc.stderr
    proc = subprocess.run(
        [
            str(bindir / "python"),
            "-c",
            "from nmrl.experiments import load_config; "
            "print(load_config('experiments/robot_world', quick=True).source)",
        ],
        cwd=outside,
        capture_output=True,
        text=True,
        env=env,
    )
    assert proc.returncode == 0, proc.stderr
    assert "site-packages" in proc.stdout and proc.stdout.strip().endswith("robot_world.toml")
