"""`mgtui comparator`: the dial-gauge test on the milled plate, with and without corrections."""

from __future__ import annotations

from pathlib import Path

from mgtui.cli import options
from mgtui.cli.progress import StderrProgress
from mgtui.procedures import comparator
from mgtui.procedures.job import Job
from mgtui.station import PLATE


def register(sub) -> None:
    k = sub.add_parser("comparator", help="dial-gauge test on the milled plate, with and without corrections",
                       description="The comparator test (thesis §5.9–5.12): teach the plate frame with the gauge, "
                       "then press every spot's faces with no correction and with each profile, and print the "
                       "tables side by side. On a cell mgtui asks when to re-mount the gauge. A stopped test "
                       "resumes with the same command.")
    options.add_cell(k, sim_help="use the built-in simulator and its gauge",
                     host_help="the MG400's address (plate, tools and dial from the station file)")
    k.add_argument("--manual", action="store_true", help="with --host: type the readings in instead of the serial dial")
    k.add_argument("--session", type=Path, required=True, help="session directory (created, or resumed)")
    k.add_argument("--profile", action="append", default=[], metavar="[NAME=]PATH",
                   help="a profile to test (repeat for several; NAME defaults to the profile's name)")
    k.set_defaults(run=cmd_comparator)


def cmd_comparator(args) -> int:
    from mgtui.report import comparator_report
    from mgtui.runtime import load_profile

    profiles = {}
    for spec in args.profile:
        name, _, path = spec.rpartition("=")
        profile = load_profile(path)
        profiles[name or profile.name] = profile
    station = options.station(args)
    with options.open_cell_for(args, station, PLATE) as cell, \
            cell.session(args.session, args.command, comparator=station.comparator_settings()) as session:
        comparator.run(Job(cell, session, progress=StderrProgress("comparator")), profiles)
        print(comparator_report(session))
    return 0
