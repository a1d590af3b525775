"""Progress of ``maskgen frames`` on stderr: step lines, rate-limited frame lines."""
import io
from pathlib import Path

from maskgen.cli.progress import LOG_EVERY_S, FrameProgress
from tests.cli.test_projector_cli import write_profile

ROOT = Path(__file__).resolve().parents[2]


class Clock:
    def __init__(self):
        self.t = 100.0

    def __call__(self):
        return self.t


def test_short_frames_print_nothing_and_long_ones_are_rate_limited():
    out, clock = io.StringIO(), Clock()
    progress = FrameProgress(out, tty=False, clock=clock)
    report = progress.step(1, 1, "cap")
    for i in range(1, 11):  # a frame done in 1 s: silent
        clock.t += 0.1
        report("grey means", i, 10)
    assert out.getvalue() == ""
    report = progress.step(1, 1, "big")
    for i in range(1, 101):  # 25 s in 0.25 s steps: 25 s expected from 0.5 s on
        clock.t += 0.25
        report("grey means", i, 100)
    lines = out.getvalue().splitlines()
    assert len(lines) == 3 and LOG_EVERY_S == 10.0  # at 0.5, 10.5 and 20.5 s
    assert "2 % (0.5 s)" in lines[0] and "82 % (20.5 s)" in lines[2]
    assert lines[0].startswith("  big: grey means") and "%" in lines[0]


def test_expected_long_frame_shows_early_on_a_terminal_and_is_erased():
    out, clock = io.StringIO(), Clock()
    progress = FrameProgress(out, tty=True, clock=clock)
    report = progress.step(2, 3, "sphere")
    clock.t += 0.6
    report("grey means", 1, 10)  # 0.6 s for a tenth: about 6 s expected
    text = out.getvalue()
    assert text.startswith("step 2/3 sphere: rendering\n")
    assert "\r  step 2/3 sphere: grey means 10 % (0.6 s)" in text
    progress.done()
    assert out.getvalue().endswith("\r")


def test_sequence_steps_are_announced_on_stderr(run, tmp_path):
    dev = write_profile(tmp_path / "dev.toml")
    seq = tmp_path / "seq.toml"
    seq.write_text(f'device = "{dev}"\n'
                   f'[[step]]\nname = "a"\ndesign = "{ROOT / "templates/cone.toml"}"\n'
                   'set = { size = 8.0 }\noffset_mm = [-5.0, 0.0]\nexposure_s = 10.0\n'
                   f'[[step]]\nname = "b"\ndesign = "{ROOT / "templates/anticone.toml"}"\n'
                   'set = { size = 8.0 }\noffset_mm = [5.0, 0.0]\nexposure_s = 10.0\n')
    res = run("frames", seq, "--out", "f")
    assert res.exit_code == 0, res.output
    assert "step 1/2 a: rendering" in res.stderr and "step 2/2 b: rendering" in res.stderr
    assert "rendering" not in res.stdout
