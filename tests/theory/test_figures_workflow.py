"""The chapter-5 figure workflow writes every figure it promises, as real PNG images."""

import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def test_thesis_figures_ch5(tmp_path):
    res = subprocess.run(
        [sys.executable, str(ROOT / "workflows" / "thesis_figures_ch5.py"), "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=300,
    )
    assert res.returncode == 0, res.stderr
    names = sorted(p.name.split("_")[0] + "_" + p.name.split("_")[1] for p in tmp_path.glob("*.png"))
    assert names == ["fig5_2", "fig5_3", "fig5_4", "fig5_5", "fig5_7", "fig5_8"]
    for png in tmp_path.glob("*.png"):
        assert png.read_bytes()[:8] == PNG_MAGIC and png.stat().st_size > 10_000
