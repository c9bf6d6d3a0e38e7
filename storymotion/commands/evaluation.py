"""`storymotion eval all`: the paper's three sub-tasks end to end, with a report;
`storymotion eval trajectory`: the paper's trajectory following; `storymotion eval stories`:
the story benchmark. Each runs its generations through the production pipeline
(evaluation.stages: the gateway's factory, embedded)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Annotated

import typer


def _stages_or_exit(db_dir: Path | None):  # noqa: ANN202 - evaluation.stages.EvalStages, imported lazily
    """The evaluation's stages on the database, or exit 1 with the database's error."""
    from evaluation.stages import load_stages
    from motiondb.database import DatabaseError

    try:
        return load_stages(db_dir)
    except DatabaseError as exc:
        typer.echo(f"error: {exc}", err=True)
        raise typer.Exit(1) from None


def register(cli: typer.Typer, groups) -> None:  # noqa: ANN001 - storymotion.cli.Groups
    @groups.eval.command("all")
    def eval_all_command(
        report: Annotated[Path, typer.Option(help="Folder for report.md, plots and results.json.")] = Path("out/eval"),
        quick: Annotated[bool, typer.Option(help="Small sizes (under 2 minutes), as the tests use.")] = False,
        seed: Annotated[int, typer.Option(help="Seed of start poses, stories and picks.")] = 0,
        data: Annotated[Path | None, typer.Option(help="Folder of BVH + label files as the evaluation set.")] = None,
        method: Annotated[str, typer.Option(help="Blend method of the pipeline runs.")] = "pmt",
        composition_split: Annotated[
            str, typer.Option(help="Composition stories: test (frozen: report, never tune) or validation (tune).")
        ] = "test",
        as_json: Annotated[bool, typer.Option("--json", help="Print the results as one JSON object.")] = False,
    ) -> None:
        """Trajectory following, temporal action composition and motion blending, with a report."""
        from evaluation.composition import SPLITS
        from evaluation.runner import eval_all

        if data is not None and not data.is_dir():
            typer.echo(f"error: --data {data} is not a folder", err=True)
            raise typer.Exit(2)
        if composition_split not in SPLITS:
            typer.echo(f"error: --composition-split must be one of {', '.join(SPLITS)}", err=True)
            raise typer.Exit(2)
        try:
            results = eval_all(report, quick=quick, seed=seed, data_dir=data, method=method,
                               composition_split=composition_split)
        except ValueError as exc:
            typer.echo(f"error: {exc}", err=True)
            raise typer.Exit(2) from None
        if as_json:
            typer.echo(
                json.dumps(
                    {k: v for k, v in results.items() if k != "composition"}
                    | {"composition": results["composition"]["summary"]}
                )
            )
        else:
            typer.echo(f"report written to {results['report']}")

    @groups.eval.command("composition")
    def eval_composition_command(
        split: Annotated[
            str, typer.Option(help="test (frozen: report, never tune) or validation (seed 0's stories: tune on it).")
        ] = "test",
        stories: Annotated[int, typer.Option(help="Stories of the split (the first N).")] = 50,
        seed: Annotated[int, typer.Option(help="Seed of the clip choice (story k: seed + k).")] = 0,
        db_dir: Annotated[Path | None, typer.Option("--db", help="Database folder (else STORYMOTION_DB_DIR).")] = None,
        method: Annotated[
            str | None, typer.Option(help="Blend method (default: pmt, or inertialization without a model).")
        ] = None,
        as_json: Annotated[bool, typer.Option("--json", help="Print the summary as one JSON object.")] = False,
    ) -> None:
        """Temporal action composition (paper Sec. 4.2): five-action stories through the production
        pipeline, scored by the clips behind each frame (evaluation.composition)."""
        from evaluation.composition import SPLITS, evaluate_composition
        from evaluation.runner import COMPOSITION_SCENE
        from evaluation.stages import default_blend_method
        from proto.v1.plan import Scene

        if split not in SPLITS:
            typer.echo(f"error: --split must be one of {', '.join(SPLITS)}", err=True)
            raise typer.Exit(2)
        if stories < 1:
            typer.echo("error: --stories must be at least 1", err=True)
            raise typer.Exit(2)
        stages = _stages_or_exit(db_dir)
        scene = Scene.model_validate_json(COMPOSITION_SCENE.read_text())
        chosen = method or default_blend_method(stages)
        summary, _ = evaluate_composition(stages, scene, stories=stories, seed=seed, method=chosen, split=split)
        summary = summary | {"method": chosen}
        if as_json:
            typer.echo(json.dumps(summary))
            return
        typer.echo(
            f"{summary['stories']} stories ({split}, {chosen}): action {summary['action_accuracy']:.1%}, "
            f"action+style {summary['action_style_accuracy']:.1%}, timing {summary['timing_error_mean_s']} s, "
            f"{summary['missed_segments']} missed"
        )

    @groups.eval.command("stories")
    def eval_stories_command(
        split: Annotated[
            str, typer.Option(help="validation (tune on it), test (frozen: report, never tune) or all.")
        ] = "validation",
        stories: Annotated[int | None, typer.Option(help="Only the first N stories of the split.")] = None,
        report: Annotated[
            Path | None, typer.Option(help="Folder for stories.md, stories.json and a top-down plot per scene.")
        ] = None,
        seed: Annotated[int, typer.Option(help="Seed of the clip choice.")] = 0,
        method: Annotated[
            str | None, typer.Option(help="Blend method (default: pmt, or inertialization without a model).")
        ] = None,
        rigs: Annotated[
            str, typer.Option(help="Rig rows, comma-separated: database, legs+20%, legs-10%, a-pose, or all "
                                   "(each story delivered on each rig and scored on it).")
        ] = "all",
        manifest: Annotated[
            Path | None, typer.Option(help="Stories manifest (default bench/stories/manifest.json; the wide split: "
                                           "bench/stories/wide.json).")
        ] = None,
        as_json: Annotated[bool, typer.Option("--json", help="Print the results as one JSON object.")] = False,
    ) -> None:
        """Whole stories (bench/stories) through the production pipeline, scored from the output
        BVH: arrival, action drift, obstacle frames, trajectory error, foot skate, jerk; on the
        database skeleton and on retargeted rigs (by_rig)."""
        from evaluation.stories import SPLITS, load_stories, run_stories
        from evaluation.story_report import write_stories_report
        from evaluation.story_rigs import parse_rigs

        if split not in SPLITS:
            typer.echo(f"error: --split must be one of {', '.join(SPLITS)}", err=True)
            raise typer.Exit(2)
        if stories is not None and stories < 1:
            typer.echo("error: --stories must be at least 1", err=True)
            raise typer.Exit(2)
        try:
            rows = parse_rigs(rigs)
        except ValueError as exc:
            typer.echo(f"error: --rigs: {exc}", err=True)
            raise typer.Exit(2) from None
        if manifest is not None and not manifest.is_file():
            typer.echo(f"error: --manifest: no file {manifest}", err=True)
            raise typer.Exit(2)
        chosen = load_stories(split, stories) if manifest is None else load_stories(split, stories, manifest)
        results, traces = run_stories(chosen, seed=seed, method=method, rigs=rows)
        results = {"split": split} | results
        if report is not None:
            results["report"] = str(write_stories_report(report, results, traces))
        if as_json:
            typer.echo(json.dumps(results))
            return
        typer.echo(
            f"{results['stories']} stories ({split}): arrival p95 {results['arrival_p95_m']} m, "
            f"max {results['arrival_max_m']} m; drift p95 {results['drift_p95_m']} m; "
            f"{results['obstacle_frames']} obstacle frames; trajectory error {results['trajectory_error_m']} m; "
            f"foot skate {results['foot_skate']}; jerk p99 {results['jerk_p99']} "
            f"(source {results['source_jerk_p99']}) m/s^3"
        )
        for rig, agg in results["by_rig"].items():
            typer.echo(f"  {rig}: arrival p95 {agg['arrival_p95_m']} m, max {agg['arrival_max_m']} m; drift p95 "
                       f"{agg['drift_p95_m']} m; trajectory error {agg['trajectory_error_m']} m; foot skate "
                       f"{agg['foot_skate']} (source {agg['source_foot_skate']})")

    @groups.eval.command("trajectory")
    def eval_trajectory_command(
        db_dir: Annotated[Path | None, typer.Option("--db", help="Database folder (else STORYMOTION_DB_DIR).")] = None,
        starts: Annotated[int, typer.Option(help="Seeded start poses per path.")] = 50,
        text: Annotated[str, typer.Option(help="Segment text of the locomotion plans.")] = "walk",
        gait: Annotated[
            str, typer.Option(help="walk: one segment with --text; speed: walk/run segments by path speed.")
        ] = "walk",
        method: Annotated[
            str | None, typer.Option(help="Blend method (default: pmt, or inertialization without a model).")
        ] = None,
        as_json: Annotated[bool, typer.Option("--json", help="Print one JSON object.")] = False,
    ) -> None:
        """Trajectory following (paper Sec. 4.1): wave, circle, square over 20 s, generated by the
        production pipeline (plan -> match -> blend) from seeded start poses."""
        from evaluation.paper_paths import start_poses
        from evaluation.stages import default_blend_method
        from evaluation.trajectory import evaluate_trajectory_following

        if gait not in ("walk", "speed"):
            typer.echo("error: --gait must be walk or speed", err=True)
            raise typer.Exit(2)
        stages = _stages_or_exit(db_dir)
        chosen = method or default_blend_method(stages)
        result, _ = evaluate_trajectory_following(
            stages, starts=starts, seed=0, method=chosen, start_pool=start_poses(stages.matcher, starts),
            text=text, gait=gait,
        )  # fmt: skip
        if as_json:
            typer.echo(json.dumps(result))
            return
        for name, r in result.items():
            typer.echo(
                f"{name:7s} trajectory error {r['trajectory_error_m']:.3f} m, "
                f"physics error {r['physics_error_m']:.4f} m ({r['runs']} runs, {chosen})"
            )

    @groups.eval.command("language")
    def eval_language_command(
        split: Annotated[
            str, typer.Option(help="validation (tune on it), test (frozen: report, never tune) or all.")
        ] = "validation",
        backend: Annotated[str, typer.Option(help="Story parser: rules or llm.")] = "rules",
        quick: Annotated[
            bool, typer.Option(help="A few validation prompts (one per category), as make test runs.")
        ] = False,
        timing: Annotated[
            bool, typer.Option(help="Also time a warm 1,000-word plan and `storymotion plan` of one sentence.")
        ] = False,
        llm_cache: Annotated[str, typer.Option(
            help="--backend llm: directory that keeps the LLM server's answers, so a rerun or a second process "
                 "asks nothing twice ('' = none).")] = ".cache/llm-answers",
        cached_only: Annotated[bool, typer.Option(
            help="--backend llm: send no request; score the prompts whose answers are in --llm-cache and name "
                 "the others as not run.")] = False,
        from_end: Annotated[bool, typer.Option(
            help="Plan the prompts last to first (a second process against a second LLM server, sharing "
                 "--llm-cache, meets the first in the middle).")] = False,
        frames: Annotated[bool, typer.Option(
            help="Also generate every prompt that says a displacement, speed, turn, no travel or repetitions "
                 "through the production pipeline (seed 0) and check its output frames (loads the models).")] = False,
        as_json: Annotated[bool, typer.Option("--json", help="Print the results as one JSON object.")] = False,
    ) -> None:
        """The language benchmark (bench/language/prompts.yaml): prompts as text-to-motion sets and
        user studies write them, planned by the scheduler and checked against what each must do."""
        from evaluation.language import SPLITS, run_language

        if split not in SPLITS:
            typer.echo(f"error: --split must be one of {', '.join(SPLITS)}", err=True)
            raise typer.Exit(2)
        if backend not in ("rules", "llm"):
            typer.echo("error: --backend must be rules or llm", err=True)
            raise typer.Exit(2)
        if cached_only and (backend != "llm" or not llm_cache):
            typer.echo("error: --cached-only needs --backend llm and --llm-cache", err=True)
            raise typer.Exit(2)
        results = run_language(split, backend, quick=quick, timing=timing,
                               llm_cache=Path(llm_cache) if llm_cache else None, cached_only=cached_only,
                               from_end=from_end, frames=frames)
        if as_json:
            typer.echo(json.dumps(results))
            return
        for f in results["failures"]:
            typer.echo(f"FAIL {f['id']}: {f['text']!r}: {'; '.join(f['why'])}")
        cats = ", ".join(f"{c} {r['right']}/{r['prompts']}" for c, r in results["by_category"].items())
        typer.echo(f"{results['right']}/{results['prompts']} right ({results['right_share']:.1%}) on "
                   f"{results['split']} ({backend}): {cats}")
        if results.get("not_run"):
            typer.echo(f"not run (no cached LLM answer): {len(results['not_run'])} of {results['of_prompts']}")
        if frames:
            fr = results["frames"]
            for f in fr["failures"]:
                typer.echo(f"FRAMES FAIL {f['id']}: {f['text']!r}: {'; '.join(f['why'])}")
            cats = ", ".join(f"{c} {r['right']}/{r['prompts']}" for c, r in fr["by_category"].items())
            typer.echo(f"frames: {fr['right']}/{fr['prompts']} right ({fr['right_share']:.1%}): {cats}")

    @groups.eval.command("characters")
    def eval_characters_command(
        split: Annotated[
            str, typer.Option(help="validation (tune on it), test (frozen: report, never tune) or all.")
        ] = "validation",
        quick: Annotated[bool, typer.Option(help="A few validation stories, as make test runs.")] = False,
        frames: Annotated[bool, typer.Option(
            help="Also generate every story through the gateway's pipeline and score the frames: hips apart at "
                 "every frame, each character's arrival, drift, obstacles, foot skate and jerk, clips shared at "
                 "once, the cost side by side with each character alone (loads the models).")] = False,
        cost_stories: Annotated[int, typer.Option(
            help="--frames: stories timed side by side (and every story with a retake; 0: none).")] = 3,
        stories: Annotated[Path | None, typer.Option(
            help="Another story file of the same format (bench/characters/stress.yaml: long stories of "
                 "back-to-back meetings).")] = None,
        backend: Annotated[str, typer.Option(
            help="Story parser: rules or llm (each character's clauses planned by the LLM at STORYMOTION_LLM_URL; "
                 "the cast analysis stays the rules').")] = "rules",
        llm_cache: Annotated[str, typer.Option(
            help="--backend llm: directory that keeps the LLM server's answers ('' = none).")] = ".cache/llm-answers",
        as_json: Annotated[bool, typer.Option("--json", help="Print the results as one JSON object.")] = False,
    ) -> None:
        """Stories with several characters (bench/characters/stories.yaml) planned by the scheduler
        and scored at plan level: verbs given to the right character, meetings within 0.5 s,
        follows and faces, the closest two hips come; one-character stories unchanged. With
        --frames, generated and scored at frame level too (evaluation.cast_frames)."""
        from evaluation.characters import SPLITS, STORIES, run_characters

        if split not in SPLITS:
            typer.echo(f"error: --split must be one of {', '.join(SPLITS)}", err=True)
            raise typer.Exit(2)
        if backend not in ("rules", "llm"):
            typer.echo("error: --backend must be rules or llm", err=True)
            raise typer.Exit(2)
        level = None
        if frames:
            from evaluation.cast_frames import FrameLevel

            level = FrameLevel(cost_stories=1 if quick else cost_stories)
        results = run_characters(split, quick=quick, frames_for=None if level is None else level.frames_for,
                                 path=STORIES if stories is None else stories.resolve(), backend=backend,
                                 llm_cache=Path(llm_cache) if llm_cache else None)
        if level is not None:
            results["frame_level"] = level.summary()
        if as_json:
            typer.echo(json.dumps(results))
            return
        for f in results["failures"]:
            typer.echo(f"FAIL {f['id']}: {'; '.join(f['why'])}")
        single = results["single_character"]
        typer.echo(
            f"{results['stories']} stories ({results['split']}): verbs {results['verbs_right']}/{results['verbs']} "
            f"to the right character ({results['verbs_right_share']:.1%}"
            + (f"; {results['verbs_right_by_fallback']} more by the rules, for "
               f"{len(results['llm_fallback_characters'])} characters the LLM gave no plan"
               if backend == "llm" else "")
            + f"); meets {results['meets_within_0_5_s']}/"
            f"{results['meets']} within 0.5 s; follows {results['follows_found']}/{results['follows']}; faces "
            f"{results['faces_found']}/{results['faces']}; closest hips {results['min_plan_hip_separation_m']} m; "
            f"one-character stories unchanged {single['unchanged']}/{single['stories']}")
        if level is not None:
            fl = results["frame_level"]
            typer.echo(
                f"frames: {fl['generated']}/{fl['stories']} generated, {fl['characters']} characters; "
                f"{fl['close_frames']} frames with hips under 0.5 m (closest {fl['min_hip_distance_m']} m); "
                f"{fl['shared_clip_frames']} frames of a clip shared at once; arrival p95 {fl['arrival_p95_m']} m, "
                f"max {fl['arrival_max_m']} m (to each walk's planned end: max "
                f"{fl['arrival_to_planned_end_max_m']} m); drift p95 {fl['drift_p95_m']} m; "
                f"{fl['obstacle_frames']} obstacle frames; cost cast / alone (max) wall "
                f"{fl['cost_cast_over_alone_wall_max']}, cpu {fl['cost_cast_over_alone_cpu_max']}")
