"""`mgtui --sim` / `mgtui --host H`: the terminal app on a cell."""

from __future__ import annotations

import sys
from pathlib import Path

from mgtui.cli import options

SESSIONS = Path("sessions")
"""Where the app keeps its sessions; without --session it reopens the one written last (or names a new one)."""
SIM_SECONDS_PER_MOVE = 0.01
"""The terminal app paces the simulated arm so a gathering can be watched (and cancelled)."""


def run_app(args) -> int:
    if not (args.sim or args.host):
        print("mgtui: error: no robot given — `mgtui --sim` for the built-in simulator, "
              "`mgtui --host ADDRESS` for an MG400", file=sys.stderr)
        return 1
    from mgtui.storage.session import latest_gathering, new_session_path
    from mgtui.tui.app import MgtuiApp
    from mgtui.tui.person import TuiPerson

    station = options.station(args)
    session = args.session or latest_gathering(SESSIONS) or new_session_path(SESSIONS)
    args.seconds_per_move = SIM_SECONDS_PER_MOVE
    target = options.target(args)
    settings = station.gather_settings(camera_binning=args.camera)
    app = MgtuiApp(target, station, session, settings, TuiPerson(args.origin, args.x_point), step=args.step)
    try:
        app.run(mouse=False)
    finally:
        app.bench.close()          # off the event loop: the robot is left stopped, every link released
    return app.return_code or 0    # 1 after a crash Textual reported
