// The timeline under the views: one block per plan segment (width = duration) with its text,
// the caption its retrieval pick matched and any warning; the current one is highlighted and a
// playhead marks the time. Clicking a block seeks to its start.

import { SEGMENT_COLOURS } from "./view2d.js";

export class Timeline {
  constructor(root, onSeekS) {
    this.root = root;
    this.onSeekS = onSeekS;
    this.plan = null;
    this.blocks = [];
    this.active = -1;
    this.playhead = null;
  }

  setPlan(plan) {
    this.plan = plan;
    this.root.replaceChildren();
    this.blocks = [];
    this.active = -1;
    if (!plan) return;
    const track = document.createElement("div");
    track.className = "tl-track";
    for (const seg of plan.segments) {
      const block = document.createElement("button");
      block.type = "button";
      block.className = "tl-seg";
      block.dataset.index = String(seg.index);
      block.style.flexGrow = String(Math.max(seg.end_s - seg.start_s, 0.05));
      block.style.borderTopColor = SEGMENT_COLOURS[seg.index % SEGMENT_COLOURS.length];
      const where = seg.location ? ` → ${seg.location}` : "";
      block.title = `${seg.text}${where} (${seg.start_s.toFixed(1)}–${seg.end_s.toFixed(1)} s)` +
        (seg.source ? `\nfrom: “${seg.source}”` : "");
      block.innerHTML = `<span class="tl-text"></span><span class="tl-caption"></span><span class="tl-warn"></span>`;
      block.querySelector(".tl-text").textContent = `${seg.index + 1}. ${seg.text}${where}`;
      block.querySelector(".tl-caption").textContent = "…";
      block.addEventListener("click", () => this.onSeekS(seg.start_s));
      track.appendChild(block);
      this.blocks.push(block);
    }
    this.playhead = document.createElement("div");
    this.playhead.className = "tl-playhead";
    track.appendChild(this.playhead);
    this.root.appendChild(track);
    if (plan.warnings && plan.warnings.length) {
      const warn = document.createElement("div");
      warn.className = "tl-plan-warnings";
      warn.textContent = `⚠ ${plan.warnings.join(" · ")}`;
      this.root.appendChild(warn);
    }
  }

  /**
   * Show what retrieval matched for a segment: pick {segment_index, caption, similarity, warnings}.
   * A long segment may be tiled by several picks; the block lists their captions in order.
   */
  setPick(pick) {
    const block = this.blocks[pick.segment_index];
    if (!block) return;
    const sim = typeof pick.similarity === "number" ? ` (${pick.similarity.toFixed(2)})` : "";
    const caption = `“${pick.caption || (pick.clip ? `clip ${pick.clip.clip_id}` : "?")}”${sim}`;
    const captions = (block._captions = [...(block._captions || []), caption]);
    block.querySelector(".tl-caption").textContent = captions.join(" · ");
    block.title += `\nmatched: ${caption}`;
    const warnings = (block._warnings = [...(block._warnings || []), ...(pick.warnings || [])]);
    if (warnings.length) {
      block.classList.add("has-warning");
      block.querySelector(".tl-warn").textContent = `⚠ ${[...new Set(warnings)].join("; ")}`;
      for (const w of pick.warnings || []) block.title += `\n⚠ ${w}`;
    }
  }

  /** Highlight the segment playing at time tS; returns its index (-1 if none). */
  update(tS) {
    if (!this.plan) return -1;
    const segs = this.plan.segments;
    let idx = segs.findIndex((s) => tS >= s.start_s && tS < s.end_s);
    if (idx < 0 && segs.length && tS >= segs[segs.length - 1].start_s) idx = segs.length - 1;
    if (idx !== this.active) {
      if (this.blocks[this.active]) this.blocks[this.active].classList.remove("active");
      if (this.blocks[idx]) this.blocks[idx].classList.add("active");
      this.active = idx;
    }
    if (this.playhead && this.plan.duration_s > 0) {
      this.playhead.style.left = `${Math.min(100, (100 * tS) / this.plan.duration_s)}%`;
    }
    return idx;
  }
}
