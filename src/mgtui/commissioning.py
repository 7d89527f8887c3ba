"""The commissioning record's own sections of a report (`report --html`, the app's export step): the
profile's identity, every step's verdict, the dial test and every verification of the profile found
beside the gathering, and a sign-off line. HTML parts only; the pictures and tables are
report_pictures'.
"""

from __future__ import annotations

from pathlib import Path

from mgtui.escaping import html_text
from mgtui.procedures import verdicts, verify
from mgtui.report import comparator_report
from mgtui.runtime import Profile
from mgtui.storage.session import Journal, Session

LABELS = {"test": "moved-board test"}
"""How the record names a step where its app name says too little."""


def comparator_beside(session: Journal) -> Path:
    """Where the app keeps a gathering's dial test: NAME-comparator beside it."""
    return session.path.with_name(session.name + "-comparator")


def verifications(gathering: Path, profile: Profile) -> list[Path]:
    """Every verification of `profile` beside the gathering folder, oldest first: the app's
    NAME-verify-TIME and `mgtui verify`'s verify-PROFILE-TIME."""
    parent = Path(gathering).parent
    found = {*parent.glob(f"{Path(gathering).name}-verify-*"), *parent.glob(f"verify-{profile.path.stem}-*")}
    return sorted(p for p in found if p.is_dir())


def project_dir(profile_path: Path, suffix: str = "") -> Path:
    """Where the app writes a profile's DobotStudio Pro project (`-check`: its first-contact check): beside it."""
    return profile_path.with_name(profile_path.stem + "-dobot" + suffix)


def _verification(session: Journal, profile: Profile | None) -> list[str]:
    """A verification session's record: its verdict against the profile it checked."""
    if profile is None:
        said = "its verdict needs the profile it checked (--profile)"
    else:
        found = verify.recorded(session, profile)
        said = verdicts.verified(found).text() if found is not None else "not finished"
    return ["<h2>Verification</h2>", f"<p>{html_text(said)}</p>"]


def _item(label: str, v: verdicts.Verdict | None) -> str:
    said = html_text(v.text()) if v is not None else "not run"
    return f"<li><b>{html_text(label)}</b>: {said}</li>"


def sections(session: Journal, profile: Profile | None, comparator: Path | None = None) -> list[str]:
    """The record's HTML parts for the gathering `session` (and its profile, when there is one)."""
    parts = []
    if profile is not None:
        p, sel = profile.meta["profile"], profile.meta.get("selection")
        picked = f"; {html_text(sel['by'])}" if sel else ""
        parts.append("<h2>Profile</h2><ul>"
                     f"<li>name <b>{html_text(p['name'])}</b>, file {html_text(str(profile.path))}</li>"
                     f"<li>model {html_text(p['method'])}{picked}</li>"
                     f"<li>checksum {html_text(p['checksum'])}, written {html_text(p['created'])}</li>"
                     f"<li>robot {html_text(session.manifest.robot.name)}, gathered "
                     f"{html_text(session.manifest.created)}</li></ul>")
    if verify.is_verification(session):
        return parts + _verification(session, profile)
    if session.manifest.gather is not None:
        judged = []
        for step, judge in verdicts.GATHERING.items():
            judged.append((LABELS.get(step, step), judge(session)))
            if step == "repeatability" and profile is not None:
                judged.append(("fit", verdicts.fit(profile, session)))
        if profile is not None and profile.path is not None:
            written = [(project_dir(profile.path, suffix) / "global.lua").exists() for suffix in ("", "-check")]
            judged.append(("export", verdicts.exported(*written)))
        parts.append("<h2>Verdicts</h2><ul>" + "".join(_item(step, v) for step, v in judged) + "</ul>")
    comparator = comparator or (comparator_beside(session) if session.manifest.gather is not None else None)
    if session.manifest.comparator is not None:
        parts += _dial(session)
    elif comparator is not None and comparator.is_dir():
        with Session.read(comparator) as dial:
            parts += _dial(dial)
    else:
        parts.append("<h2>Dial-gauge test</h2><p>not run (no session "
                     f"{html_text(str(comparator)) if comparator else ''} beside the gathering)</p>")
    if profile is not None and session.manifest.gather is not None:
        checks = []
        for folder in verifications(session.path, profile):
            with Session.read(folder) as s:
                found = verify.recorded(s, profile)
            said = html_text(verdicts.verified(found).text()) if found is not None else "not finished"
            checks.append(f"<li>{html_text(folder.name)}: {said}</li>")
        parts.append("<h2>Verifications</h2>" + (f"<ul>{''.join(checks)}</ul>" if checks else "<p>none yet</p>"))
    parts.append("<h2>Sign-off</h2><p>Commissioned by ______________________________ "
                 "on ______________ &nbsp; signature ______________________</p>")
    return parts


def _dial(session: Journal) -> list[str]:
    v = verdicts.comparator(session)
    return ["<h2>Dial-gauge test</h2>", f"<p>{html_text(v.text()) if v is not None else 'not complete'}</p>",
            f"<pre>{html_text(comparator_report(session))}</pre>"]
