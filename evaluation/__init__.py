"""The evaluation suite: the paper's three sub-tasks on the full pipeline, with a report.

- trajectory following (Sec. 4.1): wave, circle and square through plan -> match -> blend;
- temporal action composition (Sec. 4.2): seeded five-action stories, scored automatically;
- motion blending (Sec. 4.3): the blender's table on held-out files.
`storymotion eval all --report DIR` runs all three and writes DIR/report.md with PNG plots.

Scoring and reporting are apart. Running: stages (the production pipeline, built once), render,
runner (`eval all`). Scoring, numbers only: trajectory with paper_paths, composition, quality,
stories with story_metrics, story_timeline, story_rigs and bvh_scoring, and the benchmarks of
language (language_checks), characters and cast_frames. Reporting, which reads the scores
and writes files: report (report.md, results.json, the sub-tasks' plots, beside the paper's
numbers), story_report (the story benchmark's Markdown, stories.md and stories.json) and
story_plots (its top-down plots).
"""
