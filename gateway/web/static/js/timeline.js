// The timeline under the views: one block per plan segment (width = duration) with its text,
// the caption its retrieval pick matched and any warning; the current one is highlighted and a
// playhead marks the time. Clicking a block seeks to its start; double-clicking it edits its
// duration and its text, dragging its right edge (the handle) changes its duration
// (onEdit(segment, {duration_s, text})): the page regenerates only the changed tail and marks
// the segments that were redone.

import { SEGMENT_COLOURS } from "./view2d.js";

export class Timeline {
  constructor(root, onSeekS, onEdit = null) {
    this.root = root;
    this.onSeekS = onSeekS;
    this.onEdit = onEdit;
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
      if (this.onEdit) {
        block.addEventListener("dblclick", () => this.editSegment(block, seg));
        block.appendChild(this._edgeHandle(block, seg));
      }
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

  /**
   * Inline fields over the block: its duration (seconds) and its text (the caption retrieval
   * matches). Enter in either applies what changed (onEdit), Escape leaves them.
   */
  editSegment(block, seg) {
    if (block.querySelector(".tl-edit")) return;
    const seconds = (seg.end_s - seg.start_s).toFixed(1);
    const input = document.createElement("input");
    input.type = "number";
    input.className = "tl-edit";
    input.min = "0.5";
    input.step = "0.5";
    input.value = seconds;
    input.setAttribute("aria-label", `Duration of segment ${seg.index + 1}, seconds`);
    const text = document.createElement("input");
    text.type = "text";
    text.className = "tl-edit-text";
    text.maxLength = 200;
    text.value = seg.text;
    text.setAttribute("aria-label", `Text of segment ${seg.index + 1}`);
    const close = () => { input.remove(); text.remove(); };
    for (const field of [input, text]) {
      field.addEventListener("click", (e) => e.stopPropagation());
      field.addEventListener("dblclick", (e) => e.stopPropagation());
      field.addEventListener("keydown", (e) => {
        e.stopPropagation();
        if (e.key === "Enter" && Number(input.value) > 0 && text.value.trim()) {
          const changes = {};
          if (input.value !== seconds) changes.duration_s = Number(input.value);
          if (text.value.trim() !== seg.text) changes.text = text.value.trim();
          close();
          if (Object.keys(changes).length) this.onEdit(seg, changes);
        } else if (e.key === "Escape") {
          close();
        }
      });
    }
    block.appendChild(input);
    block.appendChild(text);
    input.focus();
    input.select();
  }

  /** The block's right edge: drag it to change the segment's duration (released: onEdit). */
  _edgeHandle(block, seg) {
    const handle = document.createElement("span");
    handle.className = "tl-handle";
    handle.title = "Drag to change the duration";
    const original = Math.max(seg.end_s - seg.start_s, 0.05);
    let drag = null;
    handle.addEventListener("click", (e) => e.stopPropagation());
    handle.addEventListener("dblclick", (e) => e.stopPropagation());
    handle.addEventListener("pointerdown", (e) => {
      e.preventDefault();
      e.stopPropagation();
      const track = block.parentElement.getBoundingClientRect();
      drag = { x: e.clientX, perS: track.width / Math.max(this.plan.duration_s, 0.05) };
      handle.setPointerCapture(e.pointerId);
    });
    handle.addEventListener("pointermove", (e) => {
      if (!drag) return;
      const seconds = Math.max(0.5, original + (e.clientX - drag.x) / drag.perS);
      block.style.flexGrow = String(seconds);
      block.dataset.dragS = seconds.toFixed(1);
    });
    const release = (e) => {
      if (!drag) return;
      drag = null;
      if (handle.hasPointerCapture(e.pointerId)) handle.releasePointerCapture(e.pointerId);
      const seconds = Number(block.dataset.dragS || original.toFixed(1));
      delete block.dataset.dragS;
      if (Math.abs(seconds - original) >= 0.05) this.onEdit(seg, { duration_s: seconds });
      else block.style.flexGrow = String(original);
    };
    handle.addEventListener("pointerup", release);
    handle.addEventListener("pointercancel", release);
    return handle;
  }

  /** Mark the segments from `first` on as regenerated by the last edit (the rest were kept). */
  markRedone(first) {
    this.blocks.forEach((block, i) => block.classList.toggle("tl-redone", i >= first));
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
