// Pieces shared by the queue, run and archive pages: status badge, progress
// bar, cancel/retry buttons.
import { api } from "./api.js";
import { h, fmtDuration, runElapsed, FINAL_STATES } from "./util.js";

/**
 * Whether a run state received (answer or event) is older than the one shown.
 * The service numbers every change of a run ("revision"); two streams, or an
 * answer and a stream, can deliver changes out of order.
 */
export function isStale(next, current) {
  if (!current) return false;
  if (Number.isFinite(next.revision) && Number.isFinite(current.revision)) return next.revision < current.revision;
  const rank = (r) => [r.attempts ?? 1, FINAL_STATES.has(r.status) ? 2 : r.status === "running" ? 1 : 0, r.progress ?? 0];
  const a = rank(next);
  const b = rank(current);
  for (let i = 0; i < 3; i++) if (a[i] !== b[i]) return a[i] < b[i];
  return false;
}

export function statusBadge(run) {
  return h(`span.badge.status-${run.status}`, { dataset: { status: run.status } }, run.status);
}

export function progressBar(run) {
  const pct = Math.round(100 * (run.status === "succeeded" ? 1 : run.progress || 0));
  const bar = h("div.progress", { role: "progressbar", "aria-valuemin": 0, "aria-valuemax": 100, "aria-valuenow": pct, "aria-label": "progress" },
    h(`div.progress-fill.status-${run.status}`, { style: `width: ${pct}%` }));
  const phase = run.status === "running" || run.status === "queued" ? run.phase || run.status : run.status === "succeeded" ? "done" : run.phase || "";
  return h("div.progress-cell", {}, bar, h("span.pct", {}, `${pct} %`), h("span.phase", {}, phase));
}

export function elapsedText(run) {
  return fmtDuration(runElapsed(run));
}

/** Cancel (queued/running) or retry (failed/cancelled); onDone(run) after the server answers. */
export function runActions(run, onDone, onError = (e) => alert(e.message)) {
  const out = h("span.run-actions");
  if (!FINAL_STATES.has(run.status)) {
    out.append(h("button.secondary.small.cancel", { type: "button", onclick: async (e) => {
      e.target.disabled = true;
      try { onDone(await api(`/runs/${run.id}/cancel`, { method: "POST" })); } catch (err) { onError(err); e.target.disabled = false; }
    } }, "Cancel"));
  }
  if (run.status === "failed" || run.status === "cancelled") {
    out.append(h("button.secondary.small.retry", { type: "button", onclick: async (e) => {
      e.target.disabled = true;
      try { onDone(await api(`/runs/${run.id}/retry`, { method: "POST" })); } catch (err) { onError(err); e.target.disabled = false; }
    } }, "Retry"));
  }
  return out;
}

/** Tags (comma separated) and notes of a run, saved with PATCH /api/runs/{id}. */
export function annotationEditor(run, onSaved = () => {}, { compact = false } = {}) {
  const tagsId = `tags-${run.id}`;
  const notesId = `notes-${run.id}`;
  const tags = h("input.tags-input", { id: tagsId, type: "text", value: (run.tags || []).join(", "), placeholder: compact ? "tags" : null, "aria-label": compact ? `Tags of run ${run.id.slice(0, 8)}` : null });
  const notes = h(compact ? "input.notes-input" : "textarea.notes-input", { id: notesId, rows: compact ? null : 3, placeholder: compact ? "notes" : null, "aria-label": compact ? `Notes of run ${run.id.slice(0, 8)}` : null });
  notes.value = run.notes || "";
  const state = h("span.save-state", { role: "status" });
  let last = JSON.stringify([tags.value, notes.value]);
  const save = async () => {
    const now = JSON.stringify([tags.value, notes.value]);
    if (now === last) return;
    state.textContent = "saving…";
    try {
      const updated = await api(`/runs/${run.id}`, { method: "PATCH", body: { tags: tags.value.split(",").map((t) => t.trim()).filter(Boolean), notes: notes.value } });
      last = now;
      state.textContent = "saved";
      onSaved(updated);
    } catch (err) {
      state.textContent = `not saved: ${err.message}`;
    }
  };
  for (const el of [tags, notes]) {
    el.addEventListener("change", save);
    el.addEventListener("keydown", (e) => e.key === "Enter" && el.tagName === "INPUT" && (e.preventDefault(), save()));
  }
  if (compact) return h("div.annot-compact", {}, tags, notes, state);
  return h("div.annotations", {},
    h("div.field", {}, h("label", { for: tagsId }, "Tags (comma separated)"), tags),
    h("div.field", {}, h("label", { for: notesId }, "Notes"), notes),
    state);
}

/** The inputs that tell runs apart, in a few words ("paper-rig, constraint 3, x, 2000 Hz"). */
export function keyParams(run) {
  const s = run.spec || {};
  const m = s.model || s.base?.model || {};
  const parts = [];
  if (s.kind === "sweep" && s.base) parts.push(`sweep of ${s.base.kind}`);
  if (m.preset) parts.push(m.preset);
  if (m.longitudinal !== undefined) parts.push(`longitudinal ${typeof m.longitudinal === "object" ? `${m.longitudinal.stiffness_n_per_m} N/m` : m.longitudinal}`);
  if (m.constraint !== undefined) parts.push(`constraint ${m.constraint}`);
  if (Array.isArray(s.constraints)) parts.push(`constraints ${s.constraints.map((c) => (typeof c === "object" ? `${c.stiffness_n_per_m} N/m` : c)).join(" / ")}`);
  if (s.direction) parts.push(`impact ${s.direction} at position ${s.excitation_position ?? ""}`.trim());
  if (s.fmax_hz) parts.push(`to ${s.fmax_hz} Hz`);
  if (s.speed_kmh) parts.push(`${s.speed_kmh} km/h`);
  if (s.run_length_m) parts.push(`${s.run_length_m} m rolled`);
  return parts.join(", ");
}
