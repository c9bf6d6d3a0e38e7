"""Commands of the gateway part: `storymotion generate`, `storymotion serve`,
`storymotion service gateway`, `storymotion bench pipeline`, `storymotion bench hostile`."""

from __future__ import annotations

import json
import logging
import sys
from pathlib import Path
from typing import TYPE_CHECKING, Annotated, NoReturn

import typer

from motioncore import CANONICAL_FPS
from storymotion.commands.story_input import Fail, read_scene, read_story

if TYPE_CHECKING:
    from proto.v1.plan import Scene
    from storymotion.cli import Groups

log = logging.getLogger("storymotion.gateway")


def _fail(message: str, code: int = 1) -> NoReturn:
    typer.echo(f"error: {message}", err=True)
    raise typer.Exit(code)


def register(cli: typer.Typer, groups: Groups) -> None:
    @cli.command("generate")
    def generate(
        story: Annotated[
            Path | None, typer.Argument(help="Story text file ('-' reads stdin); or give --text.")
        ] = None,
        text: Annotated[str | None, typer.Option("--text", help="The story inline, instead of a file.")] = None,
        plan: Annotated[
            Path | None,
            typer.Option(help="A plan input JSON file (proto.v1.plan_input; `storymotion plan --json` output too) "
                         "instead of a story."),
        ] = None,
        scene: Annotated[
            Path | None, typer.Option(help="Scene JSON file (neither this nor --scene-name: the open floor).")
        ] = None,
        scene_name: Annotated[
            str | None, typer.Option(help="Name of a scene in examples/scenes or 'open-floor' (instead of --scene).")
        ] = None,
        out: Annotated[
            list[Path] | None,
            typer.Option("-o", "--out", help="Output file: .bvh, .glb, .json, .ndjson or .bin (a suffix of "
                         "gateway/formats.py's); repeat for several."),
        ] = None,
        rig: Annotated[
            Path | None,
            typer.Option(help="Retarget to this rig: a BVH or GLB of the target skeleton (names and rest pose)."),
        ] = None,
        joint_map: Annotated[
            Path | None,
            typer.Option(help="YAML/JSON of role -> rig joint name, for roles the rig's names do not say."),
        ] = None,
        seed: Annotated[int, typer.Option(help="Random seed of the clip choice.")] = 0,
        fps: Annotated[float, typer.Option(help="Output frame rate.")] = CANONICAL_FPS,
        blend_method: Annotated[
            str | None,
            typer.Option(
                help="Transition method of the blender (default: pmt, "
                "or inertialization while no trained model is installed)."
            ),
        ] = None,
        backend: Annotated[str, typer.Option(help="Story parser: rules or llm.")] = "rules",
        as_json: Annotated[bool, typer.Option("--json", help="Print one JSON summary on stdout.")] = False,
    ) -> None:
        """Generate an animation from a story, embedded (every stage in this process)."""
        from pydantic import ValidationError

        from gateway.errors import error_body
        from gateway.formats import format_for_suffix, formats
        from gateway.pipeline.factory import build_pipeline
        from gateway.settings import GatewaySettings
        from proto.v1.gateway import GenerateRequest

        outs = out or [Path("out/story.bvh")]
        for path in outs:
            if format_for_suffix(path.suffix) is None:
                suffixes = [s for f in formats() for s in f.suffixes]
                _fail(f"--out must end in one of {', '.join(suffixes)}, got {path.name!r}", 2)
        fail = _fail_as_plan(as_json)
        scene_in = read_scene(scene, scene_name, fail)
        story_text = plan_in = None
        if plan is not None:
            if story is not None or text is not None:
                fail("validation_error", "give a story (a file or --text) or --plan FILE, not both", "plan")
            plan_in = _read_plan(plan, scene_in, fail)
        else:
            story_text = read_story(story, text, fail)
            # The story and the scene are checked (planned) before the models load, with the very
            # message `storymotion plan` gives for the same mistake.
            _precheck(story_text, scene_in, backend, fail)
        rig_spec = _rig_spec(rig, joint_map) if rig is not None else None
        try:
            # a scene file goes inline, a name by name; neither: the gateway's open floor
            scene_obj = json.loads(scene_in) if isinstance(scene_in, str) else None
            request = GenerateRequest(
                story=story_text,
                plan=plan_in,
                scene=scene_obj,
                scene_name=scene_name,
                seed=seed,
                fps=fps,
                blend_method=blend_method or "pmt",
                backend=backend,
                rig=rig_spec,
            )
        except (OSError, ValueError, ValidationError) as exc:
            _, body, _ = error_body(exc) if isinstance(exc, ValidationError) else (0, None, None)
            _fail(body.message if body else str(exc), 2)
        pipeline = build_pipeline(GatewaySettings(gateway_mode="embedded"))
        if blend_method is None:
            from gateway.validation import default_blend_method

            if default_blend_method(pipeline) != "pmt":
                log.warning(
                    "no blender model for this skeleton yet (storymotion train blender makes one): "
                    "using inertialization"
                )
                request = request.model_copy(update={"blend_method": "inertialization"})
        summaries = [_generate_one(pipeline, request, path, as_json) for path in outs]
        if as_json:
            typer.echo(json.dumps(summaries[0] if len(summaries) == 1 else {"outputs": summaries}))
            return
        for summary in summaries:
            m = summary["metrics"]
            for path in summary.get("paths", [summary["path"]]):
                typer.echo(
                    f"wrote {path}: {summary['frames']} frames at {summary['fps']:g} fps "
                    f"({summary['duration_s']:.1f} s, {summary['segments']} segments)"
                )
            if "characters" in summary:  # a story with several characters
                sp = summary["spacing"]
                typer.echo(f"  {len(summary['characters'])} characters; closest hips {sp['min_hip_distance_m']} m, "
                           f"{sp['close_frames']} frames under 0.5 m; metrics are the worst character's")
                for warning in summary["warnings"]:
                    typer.echo(f"  warning: {warning}")
        typer.echo(
            f"  trajectory error {m['trajectory_error_m']:.3f} m, foot sliding {m['foot_sliding_mps']:.3f} m/s, "
            f"physics error {m['physics_error_m']:.3f} m; {summaries[-1]['sources']} source clips; "
            f"blend method {request.blend_method}"
        )
        typer.echo(f"  {summaries[-1]['attribution']}")

    def _serve(mode: str, host: str | None, port: int | None) -> None:
        from gateway.app import create_app
        from gateway.security.settings import SecuritySettings
        from gateway.settings import GatewaySettings
        from runtime import httpserver
        from runtime.server_limits import ServerLimits

        # the bind address goes into the settings: create_app refuses a public one without API keys
        settings = GatewaySettings(gateway_mode=mode, gateway_host=host) if host else GatewaySettings(gateway_mode=mode)
        # deadlines on slow headers and bodies, and a bound on connections (runtime/httpserver.py)
        httpserver.run(create_app(settings), settings.gateway_host, port or settings.gateway_port,
                       ServerLimits.from_settings(settings, SecuritySettings()), log_level="info")

    @cli.command("serve")
    def serve(
        host: Annotated[str | None, typer.Option(help="Bind address (default STORYMOTION_GATEWAY_HOST).")] = None,
        port: Annotated[int | None, typer.Option(help="Port (default STORYMOTION_GATEWAY_PORT).")] = None,
    ) -> None:
        """Run the gateway with every stage embedded in this process (API at /v1, docs at /docs)."""
        _serve("embedded", host, port)

    @groups.service.command("gateway")
    def service_gateway(
        host: Annotated[str | None, typer.Option(help="Bind address (default STORYMOTION_GATEWAY_HOST).")] = None,
        port: Annotated[int | None, typer.Option(help="Port (default STORYMOTION_GATEWAY_PORT).")] = None,
        mode: Annotated[
            str, typer.Option(help="distributed (stages at STORYMOTION_*_URL) or embedded.")
        ] = "distributed",
    ) -> None:
        """Run the gateway service; by default it reaches the stages over HTTP."""
        if mode not in ("distributed", "embedded"):
            _fail("--mode must be 'distributed' or 'embedded'", 2)
        _serve(mode, host, port)

    @groups.bench.command("pipeline")
    def bench_pipeline(
        as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
        lengths: Annotated[str, typer.Option(help="Motion lengths to time, seconds, comma-separated.")] = "60,600",
        modes: Annotated[
            str, typer.Option(help="embedded, distributed or both, comma-separated.")
        ] = "embedded,distributed",
        repeats: Annotated[int, typer.Option(help="Timed runs per measurement (median reported).")] = 3,
        quick: Annotated[bool, typer.Option(
            "--quick", help="CI's quick mode (make test): one telling (61 s), both modes, 1 run.")] = False,
    ) -> None:
        """Time to first and last frame, embedded and distributed, for the example story."""
        from bench.bench_pipeline import STORY_S, run_bench

        if quick:
            lengths, repeats = str(int(STORY_S)), 1

        result = run_bench([int(x) for x in lengths.split(",")], modes.split(","), repeats=repeats)
        typer.echo(json.dumps(result) if as_json else json.dumps(result, indent=2))

    @groups.bench.command("hostile")
    def bench_hostile(
        as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
        quick: Annotated[bool, typer.Option("--quick", help="3 of each kind, one repeat, a short story.")] = False,
        per_kind: Annotated[int | None, typer.Option(help="Hostile requests of each kind (default 50).")] = None,
        repeats: Annotated[int | None, typer.Option(help="Normal generates timed, quiet and attacked.")] = None,
        workers: Annotated[int, typer.Option(help="Hostile requests in flight at once.")] = 8,
        kinds: Annotated[str | None, typer.Option(help="Only these kinds, comma-separated (default all).")] = None,
    ) -> None:
        """A normal generate from one key while another key's hostile requests hit the gateway."""
        from bench.bench_hostile import run_bench

        result = run_bench(quick=quick, per_kind=per_kind, repeats=repeats, workers=workers,
                           only=kinds.split(",") if kinds else None)
        typer.echo(json.dumps(result) if as_json else json.dumps(result, indent=2))

    @groups.bench.command("export")
    def bench_export(
        as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
        repeats: Annotated[int, typer.Option(help="Timed runs per measurement (median reported).")] = 5,
        quick: Annotated[bool, typer.Option("--quick", help="CI's quick mode (make test): 1 run.")] = False,
    ) -> None:
        """GLB export and retargeting cost per minute of motion, against the generation time."""
        from bench.bench_export import run_bench

        result = run_bench(repeats=1 if quick else repeats)
        typer.echo(json.dumps(result) if as_json else json.dumps(result, indent=2))


    @groups.bench.command("edit")
    def bench_edit(
        as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
        quick: Annotated[bool, typer.Option(help="A 40 s plan, edits at 10 s and 30 s, one run each.")] = False,
        repeats: Annotated[int, typer.Option(help="Timed runs per measurement (median reported).")] = 3,
    ) -> None:
        """Regenerating after an edit at 50, 300 and 550 s of a 600 s plan vs a full run; the prefix bit-identical."""
        from bench.bench_edit import run_bench

        result = run_bench(quick=quick, repeats=repeats)
        typer.echo(json.dumps(result) if as_json else json.dumps(result, indent=2))

    @groups.bench.command("cast")
    def bench_cast(
        as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
        quick: Annotated[bool, typer.Option(help="One follow story (v02), one run.")] = False,
        split: Annotated[str, typer.Option(
            help="validation (default stories v01 v02 v03 v09 v13 v19) or test (the frozen split: totals, once).")
        ] = "validation",
        stories: Annotated[str | None, typer.Option(help="Story ids of bench/characters, comma-separated.")] = None,
        repeats: Annotated[int, typer.Option(help="Timed runs each way, alternating (median reported).")] = 3,
        whole: Annotated[bool, typer.Option(help="Also check whole regenerations give the retakes' frames.")] = True,
    ) -> None:
        """A story's N characters generated as a cast against each of them alone: CPU and wall, side by side."""
        from bench.bench_cast import run_bench

        if split not in ("validation", "test"):
            _fail("--split must be validation or test", 2)
        result = run_bench(stories.split(",") if stories else None, split, repeats, whole, quick)
        typer.echo(json.dumps(result) if as_json else json.dumps(result, indent=2))


def _rig_spec(rig: Path, joint_map: Path | None):  # noqa: ANN202 - proto.v1.rig.RigSpec
    """The inline RigSpec of --rig FILE (and --joint-map FILE), read and checked before the models load."""
    import base64

    import yaml

    from gateway.rigs import read_rig
    from proto.v1.rig import RigSpec

    try:
        data = rig.read_bytes()
        roles = None
        if joint_map is not None:
            loaded = yaml.safe_load(joint_map.read_text(encoding="utf-8")) or {}
            roles = loaded.get("roles", loaded) if isinstance(loaded, dict) else None
            if not isinstance(roles, dict) or not all(isinstance(v, str) for v in roles.values()):
                _fail(f"--joint-map {joint_map}: expected a mapping of role -> joint name (or roles: {{...}})", 2)
            roles = {str(k): str(v) for k, v in roles.items()}
        _, fmt, note = read_rig(data, rig.name, roles)
    except (OSError, ValueError, yaml.YAMLError) as exc:
        _fail(f"--rig {rig}: {exc}", 2)
    log.info("rig %s: %s", rig, note)
    if fmt == "glb":
        return RigSpec(glb_base64=base64.b64encode(data).decode(), joint_map=roles)
    return RigSpec(bvh=data.decode("utf-8", errors="replace"), joint_map=roles)


def _read_plan(path: Path, scene_in: Scene | str, fail: Fail):  # noqa: ANN202 - PlanInput
    """The plan input of `--plan` (a timed plan is read as one), timed once against the scene
    before the models load; a mistake fails as `storymotion plan` does, naming the field."""
    from pydantic import ValidationError

    from proto.v1.errors import field_path
    from proto.v1.plan_input import PlanInput
    from services.scheduler.domain import Scheduler, SchedulerError
    from services.scheduler.domain.plan_input import plan_from_input

    try:
        plan_in = PlanInput.model_validate_json(path.read_bytes())
    except OSError as exc:
        fail("invalid_input", f"Cannot read plan file {path}: {exc}", "plan")
    except ValidationError as exc:
        err = exc.errors()[0]
        field = field_path(err["loc"], "plan")
        fail("validation_error", f"{field}: {err['msg']}", field)
    try:
        plan_from_input(Scheduler(), plan_in, scene_in)
    except SchedulerError as exc:
        fail(exc.type, exc.message, exc.field)
    return plan_in


def _fail_as_plan(as_json: bool) -> Fail:
    """A failure in the format of `storymotion plan`: the error envelope on stdout with --json,
    the message on stderr, exit 2."""
    from proto.v1.errors import error_envelope

    def fail(type_: str, message: str, field: str | None) -> NoReturn:
        if as_json:
            typer.echo(json.dumps(error_envelope(type_, message, field)))
        typer.echo(f"error: {message}" + (f" (field: {field})" if field else ""), err=True)
        raise typer.Exit(2)

    return fail


def _precheck(text: str, scene_in: Scene | str, backend: str, fail: Fail) -> None:
    """Plan once with the scheduler (a fraction of a second); on a mistake, fail as `plan` does."""
    from services.scheduler.domain import Scheduler, SchedulerError

    if backend not in ("rules", "llm"):
        fail("validation_error", f"Unknown backend '{backend}'; use rules or llm.", "backend")
    try:
        Scheduler().plan(text, scene_in, backend=backend)  # type: ignore[arg-type]
    except SchedulerError as exc:
        fail(exc.type, exc.message, exc.field)


def _generate_one(pipeline, request, out: Path, as_json: bool) -> dict:  # noqa: ANN001 - Pipeline, GenerateRequest
    """Run one generation into `out` (format from the suffix); the summary of the result."""
    from tqdm import tqdm

    from gateway.errors import GatewayError
    from gateway.formats import format_for_suffix

    spec = format_for_suffix(out.suffix)
    assert spec is not None  # generate() checked every --out suffix
    fmt = spec.name
    try:
        generation = pipeline.start(request.model_copy(update={"format": fmt}))
    except GatewayError as exc:
        if exc.field != "format" or fmt != "bvh":
            _fail_with(exc)
        # a story with several characters: one BVH per character (out.<name>.bvh)
        try:
            cast_generation = pipeline.start(request.model_copy(update={"format": "json"}))
        except Exception as again:  # noqa: BLE001 - every failure is reported with the envelope's message
            _fail_with(again)
        return _cast_bvh_summary(cast_generation, out, request)
    except Exception as exc:  # noqa: BLE001 - every failure is reported with the envelope's message
        _fail_with(exc)
    if getattr(generation, "cast_story", False):
        return _cast_summary(generation, out, spec, request)
    done: dict = {}
    bar = tqdm(total=generation.nframes, unit="frame", file=sys.stderr, disable=as_json or not sys.stderr.isatty())
    events = generation.events

    def watch():  # noqa: ANN202 - pass the events through, count frames, keep "done"
        for kind, payload in events():
            if kind == "frames":
                bar.update(payload.nframes)
            elif kind == "done":
                done.update(payload.model_dump(mode="json"))
            yield kind, payload

    generation.events = watch  # type: ignore[method-assign]
    out.parent.mkdir(parents=True, exist_ok=True)
    try:
        with generation, out.open("wb") as fh:
            for data in spec.encoder(generation):
                fh.write(data)
    finally:
        bar.close()
    if not done:
        _fail(f"generation failed; {out} is incomplete (see the log above)")
    return {
        "path": str(out),
        "format": fmt,
        "frames": generation.nframes,
        "fps": generation.fps,
        "duration_s": generation.plan.duration_s,
        "segments": len(generation.plan.segments),
        "blend_method": request.blend_method,
        "metrics": done["metrics"],
        "sources": len(done["sources"]),
        "attribution": done["attribution"],
        "planned_duration_s": generation.planned.duration_s,
        "timeline": done["timeline"],
        "synthesized_share": done["synthesized_share"],
    }


def _fail_with(exc: BaseException) -> NoReturn:
    from gateway.errors import error_body

    status, body, _ = error_body(exc)
    _fail(f"{body.message}" + (f" (field: {body.field})" if body.field else ""), 2 if status < 500 else 1)


def _cast_summary(generation, out: Path, spec, request, paths: list[Path] | None = None) -> dict:  # noqa: ANN001
    """The summary of a story with several characters (CastGeneration) written to `out` (or `paths`)."""
    from gateway.encoders.cast import encoder_for

    if paths is None:
        out.parent.mkdir(parents=True, exist_ok=True)
        with generation, out.open("wb") as fh:
            for data in encoder_for(generation, spec)(generation):
                fh.write(data)
    runs = generation.runs
    metrics = {k: max(float(getattr(r.done.metrics, k)) for r in runs) for k in type(runs[0].done.metrics).model_fields}
    spacing = generation.outcome.spacing
    return {
        "path": str(out),
        "paths": [str(p) for p in paths or [out]],
        "format": spec.name if paths is None else "bvh",
        "frames": generation.nframes,
        "fps": generation.fps,
        "duration_s": max(r.plan.duration_s for r in runs),
        "segments": sum(len(r.plan.segments) for r in runs),
        "blend_method": request.blend_method,
        "metrics": metrics,  # the worst character's, per metric
        "sources": len({s.clip_id for r in runs for s in r.done.sources}),
        "attribution": runs[0].done.attribution,
        "characters": [{"name": r.name, "frames": r.nframes, "seed": r.seed,
                        "metrics": r.done.metrics.model_dump(mode="json")} for r in runs],
        "spacing": {"min_hip_distance_m": spacing.min_hip_distance_m, "close_frames": spacing.close_frames},
        "warnings": generation.outcome.warnings,
    }


def _cast_bvh_summary(generation, out: Path, request) -> dict:  # noqa: ANN001 - CastGeneration, GenerateRequest
    from gateway.encoders.cast import cast_bvh_files

    out.parent.mkdir(parents=True, exist_ok=True)
    with generation:
        paths = cast_bvh_files(generation, out)
    return _cast_summary(generation, out, None, request, paths)
