"""Render the README tour pictures with maskgen itself: python docs/make_tour.py"""
from __future__ import annotations

import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
ROOT = HERE.parent
IMG = HERE / "img"

SCENES = {
    "cone": ["cone", "--lambda", "0.8", "--size", "20"],
    "anticone": ["anticone", "--lambda", "0.8", "--size", "20"],
    "array": ["array", "--lambda", "0.8", "--size", "40", "--nx", "2", "--ny", "2"],
    "bistrip": ["bistrip", "--lambda", "0.8", "--teeth", "4"],
    "bistrip-straight": ["bistrip", "--lambda", "0.8", "--join", "straight"],
    "snap": ["snap", "--lambda", "0.8", "--input", str(ROOT / "templates/data/blob.csv"),
             "--tooth", "1", "--size", "30"],
}


DISKS = {
    "disk-sphere": ["disk", "sphere", "--radius", "10", "--curvature-radius", "7"],
    "disk-negative-k": ["disk", "negative-k", "--radius", "10", "--hole", "5",
                        "--curvature-radius", "5.976"],
}


def main() -> None:
    IMG.mkdir(parents=True, exist_ok=True)
    for name, args in SCENES.items():
        out = IMG / f"{name}.png"
        subprocess.run([sys.executable, "-m", "maskgen", *args, "--dpi", "300", "--margin", "6",
                        "--out", str(out), "--force"], check=True)
    for name, args in DISKS.items():
        out = IMG / f"{name}.png"
        subprocess.run([sys.executable, "-m", "maskgen", *args, "--calibration", "demo", "--dpi", "200",
                        "--out", str(out), "--plot", str(IMG / f"{name}-plot.png"), "--force"],
                       check=True)
    subprocess.run([sys.executable, "-m", "maskgen", "relax", "--thickness", "0.2", "--out",
                    str(IMG / "relax-cone.png"), "--force", "cone", "--lambda", "0.8", "--size", "20"],
                   check=True)


if __name__ == "__main__":
    main()
