"""``make demo``: run what exists of the main job on the bundled sample bags.

For now, offline (no ROS graph): for every sample bag in ``bags/``, ``subsea-imu info``, and for
the simulated drops (``truth.json`` kind ``drop``) also ``subsea-imu summary`` with the bag's
initial azimuth, followed by the true values the simulator recorded.  While ``bags/`` holds none, it
writes a clearly labelled synthetic static recording (anchor hanging tip down, 200 Hz, 10 s) to a
temporary directory with :class:`~subsea_imu_ros.bagio.BagWriter` and runs ``info`` on that.
(The full pipeline demo replaces this module once the pipeline exists.)
"""

from __future__ import annotations

import sys
import tempfile
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
BAGS = REPO / "bags"


def sample_bags(folder: Path = BAGS) -> list[Path]:
    """rosbag2 directories (with metadata.yaml) and ROS 1 .bag files directly in ``folder``."""
    if not folder.is_dir():
        return []
    found = [p for p in folder.iterdir() if (p.is_dir() and (p / "metadata.yaml").is_file())
             or (p.is_file() and p.suffix == ".bag")]
    return sorted(found)


def synthetic_static_bag(path: Path) -> Path:
    """10 s at 200 Hz of an IMU at rest with body +x (the anchor axis) pointing down.

    REP-145 specific force: the axis pointing down reads -g, so f_b = (-9.80665, 0, 0) m/s^2 plus
    white noise (0.02 m/s^2, 0.002 rad/s, seeded).  Written as mcap.
    """
    import numpy as np

    from .bagio import write_imu_bag
    from .core.frames import STANDARD_GRAVITY_MPS2
    from .core.types import ImuSamples

    n, dt_ns = 2000, 5_000_000
    rng = np.random.default_rng(2010)
    t_ns = 1_765_000_000_000_000_000 + np.arange(n, dtype=np.int64) * dt_ns
    f_b = np.tile([-STANDARD_GRAVITY_MPS2, 0.0, 0.0], (n, 1)) + rng.normal(0.0, 0.02, (n, 3))
    omega_b = rng.normal(0.0, 0.002, (n, 3))
    return write_imu_bag(path, ImuSamples(t_ns, omega_b, f_b, frame_id="imu_link"))


def main(argv: list[str] | None = None) -> int:
    from .cli import main as cli_main

    bags = sample_bags()
    if bags:
        from .core.simulate import read_truth

        rc = 0
        for bag in bags:
            name = bag.relative_to(REPO)
            print(f"== subsea-imu info {name}", flush=True)
            rc = max(rc, cli_main(["info", str(bag)]))
            truth = read_truth(bag) if bag.is_dir() else None
            if truth and truth.get("kind") == "drop":
                az = f"{truth['initial_azimuth_deg']:g}"
                print(f"\n== subsea-imu summary {name} --initial-azimuth-deg {az}", flush=True)
                rc = max(rc, cli_main(["summary", str(bag), "--initial-azimuth-deg", az]))
                print("  truth (truth.json): inclination {final_inclination_deg:.2f} deg, azimuth "
                      "{final_azimuth_deg:.2f} deg, heading {final_heading_deg:.2f} deg, terminal velocity "
                      "{terminal_velocity_mps:.2f} m/s".format(**truth), flush=True)
            print(flush=True)
        return rc
    with tempfile.TemporaryDirectory(prefix="subsea_imu_demo_") as tmp:
        print("== no sample bag in bags/ yet: writing a SYNTHETIC static recording "
              "(10 s, 200 Hz, tip down) and inspecting it", flush=True)
        from .core.errors import SubseaImuError

        try:
            bag = synthetic_static_bag(Path(tmp) / "synthetic_static")
        except SubseaImuError as err:
            sys.stderr.write(f"error: {err}\n")
            return err.exit_code
        print(f"== subsea-imu info {bag}", flush=True)
        return cli_main(["info", str(bag)])


if __name__ == "__main__":
    sys.exit(main())
