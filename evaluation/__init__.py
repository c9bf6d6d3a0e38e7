"""The evaluation suite: the paper's three sub-tasks on the full pipeline, with a report.

- trajectory following (Sec. 4.1): wave, circle and square through plan -> match -> blend;
- temporal action composition (Sec. 4.2): seeded five-action stories, scored automatically;
- motion blending (Sec. 4.3): the blender's table on held-out files.
`storymotion eval all --report DIR` runs all three and writes DIR/report.md with PNG plots.
"""
