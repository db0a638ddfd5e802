"""``dea-gym calibrate``: a twin of your actuator from your rig's records (:mod:`dea_gym.calibration`).

- ``dea-gym calibrate --template DIR``: the identification signals to play on the rig and an
  example rig file;
- ``dea-gym calibrate --rig RIG --records DIR --out my-rig.json``: the fitted profile file, a plant
  wherever a profile name is, and its report beside it.
"""

from __future__ import annotations

import argparse
import shlex
from pathlib import Path
from typing import TYPE_CHECKING

from dea_gym.outputs import check_output_file, check_writable_folder

if TYPE_CHECKING:
    from dea_gym.commands import Subcommands


def add_parser(subcommands: Subcommands) -> argparse.ArgumentParser:
    parser = subcommands.add("calibrate", run, "a twin of your actuator from your rig's records, as a profile file")
    parser.add_argument(
        "--template", metavar="DIR", help="write the identification signals and an example rig file into DIR; no fit"
    )
    parser.add_argument("--rig", metavar="RIG", help="the rig file (.toml, or .json of the same tables)")
    parser.add_argument(
        "--records", metavar="DIR", help="the folder of record files (ramp*.csv, chirp*.csv, step*.csv, track-*.csv)"
    )
    parser.add_argument("--out", metavar="PROFILE", help="the profile file to write (.json); its report beside it")
    parser.add_argument(
        "--hold-out",
        metavar="NAMES",
        help="comma list of records (file names without .csv) not fitted, predicted (default: the last track-*)",
    )
    parser.add_argument("--starts", type=int, default=1, help="starting points per latency (default 1: the declared)")
    parser.add_argument("--max-nfev", type=int, default=100, help="most objective evaluations per start (default 100)")
    return parser


def run(args: argparse.Namespace) -> int:
    from dea_gym.calibration import calibrate, read_records, read_rig, write_calibration, write_template
    from dea_gym.plant.profile_file import SUFFIX

    if args.template:
        if args.rig or args.records or args.out:
            raise ValueError("--template writes the signals only; leave out --rig, --records and --out")
        check_writable_folder(args.template, "--template")
        written = write_template(args.template)
        print("\n".join(f"wrote {p}" for p in written))
        return 0
    missing = [o for o, v in (("--rig", args.rig), ("--records", args.records), ("--out", args.out)) if not v]
    if missing:
        raise ValueError(f"give {', '.join(missing)} (or --template DIR for the signals to record)")
    if not args.out.endswith(SUFFIX):
        raise ValueError(f"--out {args.out}: a profile file's name ends with {SUFFIX}")
    if not 1 <= args.starts <= 100 or not 1 <= args.max_nfev <= 10_000:
        raise ValueError("--starts must lie in [1, 100] and --max-nfev in [1, 10000]")
    out = check_output_file(args.out, "--out")
    rig = read_rig(args.rig)
    records = read_records(args.records, rig)
    held_out = None if args.hold_out is None else [n.strip() for n in args.hold_out.split(",")]
    calibration = calibrate(rig, records, held_out, starts=args.starts, max_nfev=args.max_nfev)
    profile, report = write_calibration(calibration, Path(out), _command(args))
    print(report.read_text())
    print(f"wrote {profile} and {report}")
    return 0


def _command(args: argparse.Namespace) -> str:
    """The command line that reproduces the fit of ``args`` (every option spelt out)."""
    parts = ["dea-gym", "calibrate", "--rig", args.rig, "--records", args.records, "--out", args.out]
    if args.hold_out is not None:
        parts += ["--hold-out", args.hold_out]
    return shlex.join([*parts, "--starts", str(args.starts), "--max-nfev", str(args.max_nfev)])
