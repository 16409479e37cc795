// Overlay one result of several runs on one plot (FRFs, spectra, signals),
// the legend naming each run.
import { api } from "../api.js";
import { h, runLabel, withUnit, nameUnit, fmt } from "../util.js";
import { plotDiv, draw, color, frfCurves, signalGroups } from "../plots.js";

const COMPARABLE = new Set(["frf", "spectrum", "signals", "ods", "modes", "table"]);

export async function render(view, ctx) {
  const ids = (ctx.query.get("ids") || "").split(",").filter(Boolean);
  view.append(h("div.page-head", {}, h("h1", {}, "Compare runs"), h("a.button.secondary", { href: "#/archive" }, "Back to the archive")));
  if (ids.length < 2) {
    view.append(h("p", {}, "Choose two or more runs in the archive."));
    return;
  }
  const runs = await Promise.all(ids.map((id) => api(`/runs/${encodeURIComponent(id)}`)));
  // A legend names each run by kind, id and the inputs in which the runs differ.
  const flat = runs.map((r) => flatten(r.spec || {}));
  const keys = [...new Set(flat.flatMap((f) => Object.keys(f)))];
  const differing = keys.filter((k) => new Set(flat.map((f) => JSON.stringify(f[k]))).size > 1).slice(0, 2);
  const labels = runs.map((r, i) => `${runLabel(r)}${differing.length ? ` · ${differing.map((k) => `${k.split(".").pop()} = ${fmt(flat[i][k], 4) || "—"}`).join(", ")}` : ""}`);
  const runLabelOf = (r) => labels[runs.indexOf(r)];
  const lists = await Promise.all(runs.map((r) => (r.status === "succeeded" ? api(`/runs/${r.id}/results`) : Promise.resolve([]))));
  // Items present in every run (same name and type) can be overlaid.
  const key = (e) => `${e.name}\u0000${e.type}`;
  const common = lists[0].filter((e) => e.name !== "summary" && COMPARABLE.has(e.type) && lists.every((l) => l.some((o) => key(o) === key(e))));
  view.append(h("ul.compare-runs", {}, ...runs.map((r, i) => h("li", {}, h("span.swatch", { style: `background:${color(i)}` }), h("a", { href: `#/runs/${r.id}` }, runLabelOf(r)), ` — ${r.status}`))));
  if (!common.length) {
    view.append(h("p.muted", {}, "These runs have no result in common that can be overlaid (FRFs, spectra, signals or ODS of the same name). Runs of the same kind can be compared."));
    return;
  }
  const itemSel = h("select#cmp-item", {}, ...common.map((e) => h("option", { value: key(e) }, `${e.name} (${e.type})`)));
  const sub = h("select#cmp-sub");
  const subField = h("div.control", {}, h("label#cmp-sub-label", { for: "cmp-sub" }, "Curve"), sub);
  const plot = plotDiv("compare", "", "Comparison");
  const plot2 = plotDiv("compare-phase", "", "Comparison phase");
  view.append(h("div.card", {}, h("div.controls", {}, h("div.control", {}, h("label", { for: "cmp-item" }, "Result"), itemSel), subField), plot, plot2));
  const cache = new Map();
  const fetchItem = async (run, name) => {
    const k = `${run.id}/${name}`;
    if (!cache.has(k)) cache.set(k, api(`/runs/${run.id}/results/${encodeURIComponent(name)}`, { query: { format: "json" } }));
    return cache.get(k);
  };
  let items = [];
  async function chooseItem() {
    const [name, type] = itemSel.value.split("\u0000");
    items = await Promise.all(runs.map((r) => fetchItem(r, name)));
    for (const it of items) {
      it.arrays = it.arrays || {};
      it.meta = it.meta || {};
    }
    const first = items[0];
    let options = [];
    if (type === "frf") options = (first.meta?.rows || [{ position: 1, direction: "" }]).map((r, i) => [String(i), `position ${r.position} ${r.direction || ""}`]);
    else if (type === "signals") options = signalGroups(first).groups.flatMap((g) => [...g.raw, ...g.band]).map((c) => [c, withUnit(c)]);
    else if (type === "spectrum") options = Object.keys(first.arrays).filter((k) => k !== "wavelength_m").map((c) => [c, withUnit(c)]);
    else if (type === "modes") options = [["all", "all modes"], ...[...new Set(first.meta?.families || [])].map((f) => [f, `${f} modes`])];
    else if (type === "table") options = [...new Set((first.meta?.rows || []).flatMap((r) => Object.keys(r)))].filter((k) => (first.meta.rows || []).every((r) => typeof r[k] === "number")).map((k) => [k, withUnit(k)]);
    else if (type === "ods") options = first.arrays.frequency_hz.map((f, i) => [String(i), `${fmt(f, 5)} Hz`]);
    sub.replaceChildren(...options.map(([v, t]) => h("option", { value: v }, t)));
    document.getElementById("cmp-sub-label").textContent = type === "frf" ? "Response" : type === "ods" ? "Frequency" : "Quantity";
    drawIt(type);
  }
  function drawIt(type) {
    const v = sub.value;
    plot2.hidden = type !== "frf";
    if (type === "frf") {
      const curves = items.map((it) => frfCurves(it, Number(v)));
      draw(plot, curves.map((c, i) => ({ x: c.x, y: c.mag, type: "scatter", mode: "lines", name: runLabelOf(runs[i]), line: { color: color(i) } })), {
        title: { text: "Receptance magnitude" }, xaxis: { title: { text: "frequency (Hz)" }, type: "log" }, yaxis: { title: { text: "|H| (dB re 1 m/N)" } },
      });
      draw(plot2, curves.map((c, i) => ({ x: c.x, y: c.phase, type: "scatter", mode: "lines", name: runLabelOf(runs[i]), line: { color: color(i) } })), {
        title: { text: "Phase" }, xaxis: { title: { text: "frequency (Hz)" }, type: "log" }, yaxis: { title: { text: "phase (°)" }, range: [-180, 180], dtick: 90 },
      });
    } else if (type === "signals") {
      draw(plot, items.map((it, i) => {
        const axis = it.meta?.axis || "x_m";
        return { x: it.arrays[axis], y: it.arrays[v], type: "scatter", mode: "lines", name: runLabelOf(runs[i]), line: { color: color(i), width: 1 } };
      }), { title: { text: nameUnit(v).label.replace(/^./, (c) => c.toUpperCase()) }, xaxis: { title: { text: "wheel position along the rail (m)" } }, yaxis: { title: { text: withUnit(v) } } });
    } else if (type === "spectrum") {
      draw(plot, items.map((it, i) => ({ x: it.arrays.wavelength_m.map((w) => w * 1000), y: it.arrays[v], type: "scatter", mode: "lines", name: runLabelOf(runs[i]), line: { color: color(i) } })), {
        title: { text: "Spectrum over wavelength" }, xaxis: { title: { text: "wavelength λ (mm)" }, range: [0, 200] }, yaxis: { title: { text: withUnit(v) } },
      });
    } else if (type === "modes") {
      // Mode frequencies against their rank: how a constraint moves each family.
      draw(plot, items.map((it, i) => {
        const fam = it.meta?.families || [];
        const f = it.arrays.frequency_hz.filter((_, k) => v === "all" || fam[k] === v);
        return { x: f.map((_, k) => k + 1), y: f, type: "scatter", mode: "lines+markers", name: runLabelOf(runs[i]), line: { color: color(i) } };
      }), { title: { text: `Mode frequencies${v === "all" ? "" : ` (${v})`}` }, xaxis: { title: { text: "mode number (-)" } }, yaxis: { title: { text: "natural frequency (Hz)" } } });
    } else if (type === "table") {
      const labelOf = (r) => Object.entries(r).filter(([, x]) => typeof x !== "number").map(([, x]) => (typeof x === "object" ? JSON.stringify(x) : x)).join(" ") || "";
      draw(plot, items.map((it, i) => {
        const rows = it.meta?.rows || [];
        return { x: rows.map((r, k) => labelOf(r) || String(k + 1)), y: rows.map((r) => r[v]), type: "bar", name: runLabelOf(runs[i]), marker: { color: color(i) } };
      }), { title: { text: nameUnit(v).label.replace(/^./, (c) => c.toUpperCase()) }, barmode: "group", xaxis: { title: { text: "row" }, type: "category" }, yaxis: { title: { text: withUnit(v) } } });
    } else if (type === "ods") {
      draw(plot, items.map((it, i) => {
        const k = Object.keys(it.arrays).find((a) => a.startsWith("values"));
        return { x: it.arrays.positions_m, y: it.arrays[k][Number(v)] || [], type: "scatter", mode: "lines+markers", name: runLabelOf(runs[i]), line: { color: color(i) } };
      }), { title: { text: "ODS" }, xaxis: { title: { text: "position along the rail (m)" } }, yaxis: { title: { text: "Im(receptance) (m/N)" } } });
    }
  }
  itemSel.addEventListener("change", chooseItem);
  sub.addEventListener("change", () => drawIt(itemSel.value.split("\u0000")[1]));
  await chooseItem();
}

function flatten(value, prefix = "", out = {}) {
  if (value && typeof value === "object" && !Array.isArray(value)) {
    for (const [k, v] of Object.entries(value)) flatten(v, prefix ? `${prefix}.${k}` : k, out);
  } else {
    out[prefix] = Array.isArray(value) ? JSON.stringify(value) : value;
  }
  return out;
}
