"""yade_scripts/progress.py: the progress line."""
import progress


def test_eta_from_rate():
    line = progress.progress_line(t=10.0, t_end=20.0, dt=0.01, steps_per_s=100.0, ke_per_particle=1.5)
    assert "10 / 20" in line and "ETA 0m10s" in line and "KE/N = 1.5" in line


def test_eta_unknown_and_hours():
    assert "ETA ?" in progress.progress_line(0.0, 1.0, 0.1, 0.0, 1.0)
    assert progress.format_seconds(3723) == "1h02m03s"
