"""Commands of the scheduler part: `storymotion plan`, `storymotion service scheduler`,
`storymotion bench scheduler`."""

from __future__ import annotations

import json
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, NoReturn

import typer

if TYPE_CHECKING:
    from proto.v1.cast import CastPlan
    from proto.v1.plan import Segment
    from storymotion.cli import Groups


def _fail(type_: str, message: str, field: str | None, as_json: bool, code: int = 2) -> NoReturn:
    from proto.v1.errors import error_envelope

    if as_json:
        typer.echo(json.dumps(error_envelope(type_, message, field)))
    typer.echo(f"error: {message}" + (f" (field: {field})" if field else ""), err=True)
    raise typer.Exit(code)


def _database_gait_speeds(path: Path | None) -> tuple[list[dict] | None, list[str] | None]:
    """The measured gait speeds and the distinct captions (the vocabulary, as the gateway
    sends it) of the database at `path` (or the configured one); (None, None) if there is none
    (the plan then uses the built-in speeds and words, as a scheduler service without a
    gateway does)."""
    from motiondb.database import DatabaseError, open_database
    from motiondb.settings import DatabaseSettings

    try:
        db = open_database(path or DatabaseSettings().db_dir)
        return list(db.gait_speeds["rows"]), sorted({c for clip in db.clips for c in clip.captions})
    except (DatabaseError, OSError, ValueError, KeyError) as exc:
        typer.echo(f"note: no motion database ({exc}); using the built-in gait speeds", err=True)
        return None, None


def _print_segments(segments: list[Segment], indent: str = "") -> None:
    for s in segments:
        loc = s.location or "-"
        typer.echo(f"{indent}{s.start_s:7.2f}-{s.end_s:7.2f}s  {s.kind:10s} {s.action:18s} "
                   f"{(s.style or ''):13s} {loc:12s} {s.text}")


def _print_cast(cast: CastPlan) -> None:
    """Each character's track under its name, then what ties them."""
    for m in cast.characters:
        for w in m.plan.warnings:
            typer.echo(f"warning: {m.name}: {w}", err=True)
        x, z = m.plan.start_position
        typer.echo(f"{m.name} (from ({x:g}, {z:g}) facing {m.plan.start_facing:g}"
                   + (f", style {m.style}" if m.style else "") + ")")
        _print_segments(m.plan.segments, "  ")
    for i in cast.interactions:
        when = f" at {i.at_s:.2f} s" if i.at_s is not None else ""
        where = f" at the {i.place}" if i.place else ""
        typer.echo(f"{i.character} {i.kind.replace('_', ' ')} {i.other}{where}{when} (segment {i.segment})")
    typer.echo(f"total {cast.duration_s:.2f} s, {len(cast.characters)} characters, backend {cast.backend}")


def register(cli: typer.Typer, groups: Groups) -> None:
    @cli.command("plan")
    def plan_cmd(
        story: Annotated[
            Path | None, typer.Argument(help="Story text file ('-' reads stdin); or give --text.")
        ] = None,
        text: Annotated[str | None, typer.Option("--text", help="The story inline, instead of a file.")] = None,
        scene: Annotated[Path | None, typer.Option(
            "--scene", help="Scene JSON file (examples/scenes); neither this nor --scene-name: the open floor "
            "(100 m x 100 m, no obstacles, start at the origin facing +Z).")] = None,
        scene_name: Annotated[str | None, typer.Option(
            "--scene-name", help="Name of a scene in examples/scenes or 'open-floor' (instead of --scene).")] = None,
        backend: Annotated[str, typer.Option("--backend", help="rules | llm")] = "rules",
        as_json: Annotated[bool, typer.Option("--json", help="Print the Plan as JSON.")] = False,
        db: Annotated[Path | None, typer.Option(
            "--db", help="Motion database whose measured gait speeds time the walks and whose captions are the "
            "vocabulary (else STORYMOTION_DB_DIR; without one, the built-in speeds and words).")] = None,
    ) -> None:
        """Turn a story and a scene into a timed plan (segments with paths)."""
        from proto.v1.cast import CastPlan
        from services.scheduler.domain import Scheduler, SchedulerError
        from services.scheduler.domain.open_vocabulary import lazy_encoder_matcher
        from storymotion.commands.story_input import read_scene, read_story

        def fail(type_: str, message: str, field: str | None) -> NoReturn:
            _fail(type_, message, field, as_json)

        story_text = read_story(story, text, fail)
        scene_in = read_scene(scene, scene_name, fail)
        if backend not in ("rules", "llm"):
            _fail("validation_error", f"Unknown backend '{backend}'; use rules or llm.",
                  "backend", as_json)
        gait_speeds, vocabulary = _database_gait_speeds(db)
        try:
            plan = Scheduler(caption_matcher=lazy_encoder_matcher()).plan_story(
                story_text, scene_in, backend=backend, gait_speeds=gait_speeds, vocabulary=vocabulary)  # type: ignore[arg-type]
        except SchedulerError as exc:
            _fail(exc.type, exc.message, exc.field, as_json)
        if as_json:
            typer.echo(plan.model_dump_json())
            return
        for w in plan.warnings:
            typer.echo(f"warning: {w}", err=True)
        if isinstance(plan, CastPlan):
            _print_cast(plan)
            return
        _print_segments(plan.segments)
        typer.echo(f"total {plan.duration_s:.2f} s, {len(plan.segments)} segments, "
                   f"backend {plan.backend}")

    @groups.service.command("scheduler")
    def service_cmd(
        host: Annotated[str | None, typer.Option(help="Bind address (else STORYMOTION_SCHEDULER_HOST).")] = None,
        port: Annotated[int | None, typer.Option(help="Port (else STORYMOTION_SCHEDULER_PORT).")] = None,
    ) -> None:
        """Run the scheduler HTTP service (POST /v1/plan)."""
        from runtime.service_auth import run_service
        from services.scheduler.app import create_app
        from services.scheduler.settings import SchedulerSettings

        settings = SchedulerSettings()
        run_service("scheduler", lambda: create_app(settings=settings), host or settings.scheduler_host,
                    port or settings.scheduler_port)

    @groups.bench.command("scheduler")
    def bench_cmd(
        as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
        repeats: Annotated[int, typer.Option(help="Timed runs per measurement.")] = 30,
        words: Annotated[int, typer.Option(help="Story length, words.")] = 1000,
        quick: Annotated[bool, typer.Option(
            "--quick", help="CI's quick mode (make test): a 100-word story, 3 runs.")] = False,
    ) -> None:
        """Plan latency (median) of a 1,000-word story with the embedded parser."""
        from bench.bench_scheduler import run_bench

        result = run_bench(words=100, repeats=3) if quick else run_bench(words=words, repeats=repeats)
        if as_json:
            typer.echo(json.dumps(result))
        else:
            for k, v in result.items():
                typer.echo(f"{k}: {v}")
