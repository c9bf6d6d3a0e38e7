"""`storymotion db build` and `storymotion db info`."""

from __future__ import annotations

import json
import logging
from pathlib import Path
from typing import TYPE_CHECKING, Annotated

import typer

if TYPE_CHECKING:
    from storymotion.cli import Groups

log = logging.getLogger("storymotion.db")


def import_words(report: dict | None) -> str:
    """How the files were read, once, in plain words (the details are in --json)."""
    if not report:
        return "how the files were read is not recorded (built before it was; `db build --force` records it)"
    r = report["reasons"]
    fps = ", ".join(f"{n} at {f} fps" for f, n in report["source_fps"].items())
    roles = report["roles"]
    shown = ", ".join(f"{k.replace('_', ' ')} {roles[k]}" for k in ("hips", "left_ankle", "right_toe") if roles.get(k))
    bind = report["bind_pose"]
    words = [
        f"Read as: {r['up_axis']}; {r['unit']}; {r['root_offset']}.",
        f"Files: {fps}, resampled to 30 fps where needed; "
        + (f"{bind['frames']} bind-pose frame(s) dropped from {bind['files']} file(s) (e.g. {bind['examples'][0]})."
           if bind["files"] else "no bind-pose frames found."),
        f"Roles {r['roles']} ({shown}, ...); the hips stand {report['hip_height_m']:.2f} m high, "
        f"the feet meet the floor at {report['floor_height_m']:+.2f} m.",
    ]
    if report["off_floor"]["files"]:
        words.append(f"{report['off_floor']['files']} file(s) stand off the floor by more than 10 cm "
                     f"(e.g. {', '.join(report['off_floor']['examples'])}).")
    if report.get("joint_map_file"):
        words.append(f"Overrides from {report['joint_map_file']}.")
    return " ".join(words)


def _emit(summary: dict, as_json: bool) -> None:
    if as_json:
        typer.echo(json.dumps(summary))
        return
    typer.echo(
        f"database {summary['version']} at {summary['path']}: {summary['clips']} clips, "
        f"{summary['frames']} frames ({summary['duration_s'] / 60:.1f} min) at {summary['fps']:g} fps, "
        f"{summary['joints']} joints, {len(summary['skipped'])} files skipped"
    )
    for s in summary["skipped"]:
        typer.echo(f"  skipped {s['file']}: {s['reason']}")
    typer.echo(import_words(summary.get("import")))
    rows = [r for r in summary.get("gait_speeds", {}).get("rows", []) if r["style"] is None]
    if rows:
        typer.echo("steady gait speeds (m/s, median over clips): "
                   + ", ".join(f"{r['content']} {r['steady_mps']:.2f}" for r in rows))
    typer.echo(summary["attribution"])


def register(cli: typer.Typer, groups: Groups) -> None:
    @groups.db.command("build")
    def build(
        source: Annotated[
            Path | None, typer.Option(help="Mocap folder (else STORYMOTION_MOCAP, ../shared/mocap, download).")
        ] = None,
        out: Annotated[Path | None, typer.Option(help="Database folder (else STORYMOTION_DB_DIR).")] = None,
        force: Annotated[bool, typer.Option(help="Rebuild even if the source is unchanged.")] = False,
        joint_map: Annotated[
            Path | None,
            typer.Option(help="Import overrides (roles, up axis, unit, root OFFSET rule, bind-pose frames); "
                         "default: joints.yaml beside the files."),
        ] = None,
        as_json: Annotated[bool, typer.Option("--json", help="Print one JSON summary.")] = False,
    ) -> None:
        """Build the motion database from BVH files (a no-op when the source is unchanged)."""
        from motiondb.build import BuildError, build_database
        from motiondb.joint_map import JointMapError
        from motiondb.settings import DatabaseSettings
        from motiondb.sources import SourceError, list_sources, resolve_source

        settings = DatabaseSettings()
        try:
            root = resolve_source(source, settings)
            listing = list_sources(root, settings.cache_dir, licence=settings.mocap_licence,
                                   attribution=settings.mocap_attribution)
            result = build_database(listing, out or settings.db_dir, force=force, joint_map=joint_map)
        except (SourceError, BuildError, JointMapError) as exc:
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(1) from None
        log.info("database %s", "up to date" if result.up_to_date else "built")
        _emit(result.summary, as_json)

    @groups.db.command("info")
    def info(
        path: Annotated[Path | None, typer.Option("--db", help="Database folder (else STORYMOTION_DB_DIR).")] = None,
        as_json: Annotated[bool, typer.Option("--json", help="Print one JSON summary.")] = False,
    ) -> None:
        """Summarise a built database."""
        from motiondb.database import DatabaseError, open_database
        from motiondb.settings import DatabaseSettings

        try:
            db = open_database(path or DatabaseSettings().db_dir)
        except DatabaseError as exc:
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(1) from None
        _emit(db.summary(), as_json)

    @groups.bench.command("db")
    def bench_db(
        source: Annotated[Path | None, typer.Option(help="Mocap folder (as for db build).")] = None,
        as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = True,
        quick: Annotated[bool, typer.Option(
            "--quick", help="CI's quick mode (make test): the first 8 clips, 2 opens.")] = False,
    ) -> None:
        """Time a full database build from an empty cache, a no-op rebuild, and opening it."""
        from bench.bench_db import run

        typer.echo(json.dumps(run(source, opens=2, clips=8) if quick else run(source)))
