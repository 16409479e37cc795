// Result views, chosen by the item TYPE (worker/railcorr/results.py), so that
// a new item of a known type is drawn without changes here.
//
// Every plot gets axis titles with units and a legend. Plots are Plotly divs
// with the class "plot" and data-item / data-kind attributes (the end-to-end
// tests read their .data).

import { h, fmt, nameUnit, withUnit, isComplex, newId } from "./util.js";
import { shapeViewer, frequencyPicker, rigSupports, findPeaks } from "./shapes.js";

/**
 * The one Plotly config of every plot. No "Share chart" (it would upload
 * confidential test data to Plotly's cloud), no logo, no link to the chart
 * editor; the camera button saves a PNG and an added button an SVG, both
 * named after the run and the item ("3f2a91c0-frf-magnitude.png").
 */
export function plotConfig(div) {
  const filename = imageName(div);
  return {
    responsive: true,
    displaylogo: false,
    showSendToCloud: false,
    showEditInChartStudio: false,
    showLink: false,
    sendData: false,
    modeBarButtonsToRemove: ["lasso2d", "select2d", "sendDataToCloud"],
    toImageButtonOptions: { format: "png", filename, scale: 2 },
    modeBarButtonsToAdd: [
      {
        name: "downloadSvg",
        title: "Download plot as SVG",
        icon: window.Plotly?.Icons?.disk || window.Plotly?.Icons?.["camera-retro"],
        click: (gd) => window.Plotly.downloadImage(gd, { format: "svg", filename: imageName(gd) }),
      },
    ],
  };
}

/** "RUN-ITEM-KIND" for image exports, from the data-run of the page and the plot's data-item / data-kind. */
export function imageName(div) {
  const run = div.closest?.("[data-run]")?.dataset.run || "railcorr";
  const parts = [run, div.dataset?.item, div.dataset?.kind].filter(Boolean);
  return parts.join("-").replace(/[^A-Za-z0-9._-]+/g, "_");
}

export function baseLayout(extra = {}) {
  return {
    margin: { l: 70, r: 20, t: 40, b: 110 },
    // Below the x-axis title, so that a long legend never covers the title.
    legend: { orientation: "h", x: 0, y: -0.32, yanchor: "top" },
    showlegend: true,
    hovermode: "closest",
    font: { family: "system-ui, sans-serif", size: 12 },
    paper_bgcolor: "rgba(0,0,0,0)",
    plot_bgcolor: "#fff",
    ...extra,
  };
}

export function plotDiv(kind, itemName, label) {
  return h("div.plot", { dataset: { kind, item: itemName || "" }, role: "img", "aria-label": label });
}

export function draw(div, traces, layout) {
  const full = baseLayout(layout);
  // The legend sits a fixed ~62 px under the x axis, clear of the axis title,
  // whatever the plot's height (Plotly places legends in plot fractions).
  const height = div.clientHeight || 380;
  const area = Math.max(80, height - (full.margin?.t ?? 40) - (full.margin?.b ?? 110));
  full.legend = { ...full.legend, y: -Math.min(0.8, 62 / area) };
  // Ticks as plain numbers (1e-3 to 1e6) or powers of ten, never SI letters
  // ("-189.3u" reads as a unit); titles pushed clear of long tick labels.
  for (const key of ["xaxis", "yaxis", "yaxis2", "xaxis2"]) {
    if (key === "xaxis" || key === "yaxis" || full[key]) {
      const id = key.replace("axis", "");
      const values = traces.filter((t) => (key.startsWith("x") ? (t.xaxis || "x") : (t.yaxis || "y")) === id).flatMap((t) => flatNumbers(key.startsWith("x") ? t.x : t.y));
      const top = values.reduce((m, v) => Math.max(m, Math.abs(v)), 0);
      const plain = top === 0 || (top >= 1e-3 && top < 1e6);
      full[key] = { exponentformat: plain ? "none" : "power", separatethousands: false, automargin: true, ...(full[key] || {}) };
    }
  }
  return window.Plotly.react(div, traces, full, plotConfig(div));
}

/** Finite numbers of a trace coordinate (1-D or 2-D). */
function flatNumbers(v) {
  if (!Array.isArray(v)) return [];
  const out = [];
  for (const x of v) {
    if (Array.isArray(x)) out.push(...flatNumbers(x));
    else if (typeof x === "number" && Number.isFinite(x)) out.push(x);
  }
  return out;
}

const SEQ = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#7f7f7f", "#bcbd22"];
export const color = (i) => SEQ[i % SEQ.length];

// ---------------------------------------------------------------- helpers
/** Whether a list holds rows (a 2-D array; rows not fetched yet are holes). */
const isRows = (list) => Array.isArray(list) && list.some((r) => Array.isArray(r));

function complexRow(value, row) {
  if (isComplex(value)) {
    const re = isRows(value.re) ? value.re[row] : value.re;
    const im = isRows(value.im) ? value.im[row] : value.im;
    if (!re || !im) throw new Error(`response row ${row + 1} is not loaded`);
    return { re, im };
  }
  const re = isRows(value) ? value[row] : value;
  if (!re) throw new Error(`response row ${row + 1} is not loaded`);
  return { re, im: re.map(() => 0) };
}

/**
 * An FRF item fetched with only some response rows (meta.rows_sent) gets its
 * 2-D arrays spread to their true row indices, holes elsewhere; rows fetched
 * later are merged with mergeRows.
 */
export function spreadRows(item) {
  const sent = item.meta?.rows_sent;
  const count = Array.isArray(item.meta?.rows) ? item.meta.rows.length : null;
  if (!Array.isArray(sent) || count === null) return item;
  const spread = (list) => {
    const out = new Array(count).fill(null);
    sent.forEach((r, k) => (out[r] = list[k]));
    return out;
  };
  for (const [k, v] of Object.entries(item.arrays)) {
    if (isComplex(v) && isRows(v.re)) item.arrays[k] = { re: spread(v.re), im: spread(v.im) };
    else if (isRows(v)) item.arrays[k] = spread(v);
  }
  item.rowsLoaded = new Set(sent);
  return item;
}

export function mergeRows(item, part) {
  const sent = part.meta?.rows_sent || [];
  for (const [k, v] of Object.entries(part.arrays)) {
    const into = item.arrays[k];
    if (isComplex(v) && isRows(v.re) && isComplex(into)) sent.forEach((r, j) => ((into.re[r] = v.re[j]), (into.im[r] = v.im[j])));
    else if (isRows(v) && Array.isArray(into)) sent.forEach((r, j) => (into[r] = v[j]));
  }
  for (const r of sent) item.rowsLoaded?.add(r);
}

/** |H| in dB re 1 m/N, phase in degrees. */
/** The complex FRF columns of an item (receptance first). */
export function frfColumns(item) {
  const keys = Object.keys(item.arrays).filter((k) => k !== "frequency_hz" && k !== "coherence" && isComplex(item.arrays[k]));
  return keys.length ? keys : Object.keys(item.arrays).filter((k) => k.startsWith("receptance"));
}

export function frfCurves(item, row, column) {
  const f = item.arrays.frequency_hz;
  const key = column || frfColumns(item)[0];
  const { re, im } = complexRow(item.arrays[key], row);
  const keep = f.map((v) => v > 0); // a log axis cannot show 0 Hz
  const x = f.filter((_, i) => keep[i]);
  const mag = [];
  const phase = [];
  for (let i = 0; i < f.length; i++) {
    if (!keep[i]) continue;
    const a = Math.hypot(re[i], im[i]);
    mag.push(a > 0 ? 20 * Math.log10(a) : null);
    phase.push((Math.atan2(im[i], re[i]) * 180) / Math.PI);
  }
  let coherence = null;
  if (item.arrays.coherence) {
    const c = isRows(item.arrays.coherence) ? item.arrays.coherence[row] : item.arrays.coherence;
    coherence = c.filter((_, i) => keep[i]);
  }
  return { x, mag, phase, coherence };
}

function rowsOf(item) {
  const rows = item.meta?.rows;
  if (Array.isArray(rows) && rows.length) return rows;
  const key = Object.keys(item.arrays).find((k) => k.startsWith("receptance"));
  const value = item.arrays[key];
  const n = isComplex(value) ? (isRows(value.re) ? value.re.length : 1) : 1;
  return Array.from({ length: n }, (_, i) => ({ position: i + 1, direction: "" }));
}

function rowLabel(row) {
  const x = row.x_m !== undefined ? ` (x = ${fmt(row.x_m, 4)} m)` : "";
  return `position ${row.position}${row.direction ? ` ${row.direction}` : ""}${x}`;
}

function labelled(control, text) {
  const id = newId("ctl");
  control.id = id;
  return h("div.control", {}, h("label", { for: id }, text), control);
}

function select(options, value) {
  const el = h("select");
  for (const [v, label] of options) el.append(h("option", { value: String(v) }, label));
  if (value !== undefined) el.value = String(value);
  return el;
}

function unique(values) {
  return [...new Set(values)];
}

// ---------------------------------------------------------------- frf
const QUANTITIES = {
  receptance: { power: 0, title: "Receptance", unit: "m/N" },
  mobility: { power: 1, title: "Mobility", unit: "(m/s)/N" },
  accelerance: { power: 2, title: "Accelerance", unit: "(m/s²)/N" },
};

/**
 * A receptance row turned into the chosen quantity: mobility = i w H,
 * accelerance = -w^2 H (harmonic motion e^{i w t}), w = 2 pi f.
 */
export function frfQuantity(f, re, im, quantity) {
  const p = QUANTITIES[quantity]?.power ?? 0;
  if (!p) return { re, im };
  const outRe = new Array(f.length);
  const outIm = new Array(f.length);
  for (let i = 0; i < f.length; i++) {
    const w = 2 * Math.PI * f[i];
    if (p === 1) {
      outRe[i] = -w * im[i];
      outIm[i] = w * re[i];
    } else {
      outRe[i] = -w * w * re[i];
      outIm[i] = -w * w * im[i];
    }
  }
  return { re: outRe, im: outIm };
}

function renderFrf(card, item, ctx = {}) {
  const rows = rowsOf(item);
  const positions = unique(rows.map((r) => r.position));
  const directions = unique(rows.map((r) => r.direction));
  const ref = item.meta?.reference;
  const posSel = select(positions.map((p) => [p, `position ${p}`]), ref?.position ?? positions[0]);
  const dirSel = select(directions.map((d) => [d, d ? `${d} (${{ x: "longitudinal", y: "lateral", z: "vertical" }[d] || d})` : "—"]), ref?.direction ?? directions[0]);
  const qtySel = select(Object.entries(QUANTITIES).map(([k, q]) => [k, `${q.title} (${q.unit})`]), "receptance");
  const viewSel = select([["bode", "magnitude and phase"], ["reim", "real and imaginary parts"], ["nyquist", "Nyquist (Im against Re)"]], "bode");
  const dbSel = select([["db", "dB"], ["linear", "linear"]], "db");
  const fSel = select([["log", "log"], ["linear", "linear"]], "log");
  const mag = plotDiv("frf-magnitude", item.name, "FRF magnitude");
  const phase = plotDiv("frf-phase", item.name, "FRF phase");
  const refText = ref ? `Excitation at position ${ref.position} in ${ref.direction}${ref.x_m !== undefined ? ` (x = ${fmt(ref.x_m, 4)} m)` : ""}.` : "";
  card.append(
    h("div.controls", {}, labelled(posSel, "Response position"), labelled(dirSel, "Direction"), labelled(qtySel, "Quantity"),
      labelled(viewSel, "View"), labelled(dbSel, "Magnitude"), labelled(fSel, "Frequency axis"), h("span.help", {}, refText)),
    mag,
    phase,
  );
  const hasCoherence = Boolean(item.arrays.coherence);
  const update = async () => {
    let index = rows.findIndex((r) => String(r.position) === posSel.value && String(r.direction) === dirSel.value);
    if (index < 0) index = rows.findIndex((r) => String(r.position) === posSel.value);
    if (index < 0) index = 0;
    // Rows not fetched yet (the page loads the reference response first) come on demand.
    if (ctx.ensureRow) await ctx.ensureRow(item, index);
    const columns = frfColumns(item);
    const f = item.arrays.frequency_hz;
    const q = QUANTITIES[qtySel.value];
    const label = rowLabel(rows[index]);
    const nameOf = (k) => (columns.length > 1 ? `${label}: ${nameUnit(columns[k]).label}` : label);
    const logF = fSel.value === "log";
    const db = dbSel.value === "db";
    const keep = f.map((v) => !logF || v > 0); // a log axis cannot show 0 Hz
    const x = f.filter((_, i) => keep[i]);
    const curves = columns.map((col) => {
      const row = complexRow(item.arrays[col], index);
      const v = frfQuantity(f, row.re, row.im, qtySel.value);
      const re = v.re.filter((_, i) => keep[i]);
      const im = v.im.filter((_, i) => keep[i]);
      const a = re.map((r, i) => Math.hypot(r, im[i]));
      return { re, im, mag: db ? a.map((m) => (m > 0 ? 20 * Math.log10(m) : null)) : a, phase: re.map((r, i) => (Math.atan2(im[i], r) * 180) / Math.PI) };
    });
    const style = (k) => ({ color: color(k), dash: k ? "dash" : "solid" });
    const fAxis = { title: { text: "frequency (Hz)" }, type: logF ? "log" : "linear" };
    const magTitle = db ? `|H| (dB re 1 ${q.unit})` : `|H| (${q.unit})`;
    phase.hidden = viewSel.value === "nyquist";
    if (viewSel.value === "nyquist") {
      draw(mag, curves.map((c, k) => ({ x: c.re, y: c.im, type: "scatter", mode: "lines", name: nameOf(k), text: x.map((v) => `${fmt(v, 5)} Hz`), line: style(k) })), {
        title: { text: `${q.title}: Nyquist` },
        xaxis: { title: { text: `Re(H) (${q.unit})` }, zeroline: true },
        yaxis: { title: { text: `Im(H) (${q.unit})` }, zeroline: true, scaleanchor: "x", scaleratio: 1 },
      });
      return;
    }
    const top = viewSel.value === "bode" ? curves.map((c, k) => ({ x, y: c.mag, type: "scatter", mode: "lines", name: nameOf(k), line: style(k) }))
      : curves.map((c, k) => ({ x, y: c.re, type: "scatter", mode: "lines", name: `Re: ${nameOf(k)}`, line: style(k) }));
    const layout = {
      title: { text: `${q.title} ${viewSel.value === "bode" ? "magnitude" : "real part"}${hasCoherence ? " and coherence" : ""}` },
      xaxis: fAxis,
      yaxis: { title: { text: viewSel.value === "bode" ? magTitle : `Re(H) (${q.unit})` }, domain: hasCoherence ? [0.3, 1] : [0, 1] },
    };
    if (hasCoherence) {
      // Coherence under the magnitude, on the same frequency axis: where it drops, the FRF is not to be trusted.
      const c = isRows(item.arrays.coherence) ? item.arrays.coherence[index] : item.arrays.coherence;
      top.push({ x, y: c.filter((_, i) => keep[i]), type: "scatter", mode: "lines", name: `coherence γ², ${label}`, yaxis: "y2", line: { color: color(2), width: 1 } });
      layout.yaxis2 = { title: { text: "γ² (-)" }, domain: [0, 0.2], range: [0, 1.05], anchor: "x" };
      // The frequency axis (ticks and title) under the coherence, at the bottom of both.
      layout.xaxis = { ...fAxis, anchor: "y2" };
      layout.yaxis.domain = [0.28, 1];
      mag.dataset.coherence = "below";
    }
    draw(mag, top, layout);
    if (viewSel.value === "bode") {
      draw(phase, curves.map((c, k) => ({ x, y: c.phase, type: "scatter", mode: "lines", name: nameOf(k), line: style(k) })), {
        title: { text: "Phase" },
        xaxis: fAxis,
        yaxis: { title: { text: "phase (°)" }, range: [-180, 180], dtick: 90 },
      });
    } else {
      draw(phase, curves.map((c, k) => ({ x, y: c.im, type: "scatter", mode: "lines", name: `Im: ${nameOf(k)}`, line: style(k) })), {
        title: { text: `${q.title} imaginary part` },
        xaxis: fAxis,
        yaxis: { title: { text: `Im(H) (${q.unit})` } },
      });
    }
  };
  for (const el of [posSel, dirSel, qtySel, viewSel, dbSel, fSel]) el.addEventListener("change", () => update().catch((err) => card.append(h("p.error", {}, `Could not draw: ${err.message}`))));
  return update();
}

// ---------------------------------------------------------------- ods
function renderOds(card, item, ctx = {}) {
  const f = item.arrays.frequency_hz;
  const xs = item.arrays.positions_m;
  const key = Object.keys(item.arrays).find((k) => k.startsWith("values")) || "values_m_per_n";
  const values = item.arrays[key];
  const { unit } = nameUnit(key);
  const direction = item.meta?.direction || "x";
  const peaks = Array.isArray(item.meta?.peak_frequencies_hz) && item.meta.peak_frequencies_hz.length
    ? item.meta.peak_frequencies_hz
    : findPeaks(f, values.map((row) => row.reduce((a, v) => a + Math.abs(v), 0)));
  // Start at the strongest peak: that is where an ODS is worth looking at.
  let start = 0;
  let best = -1;
  values.forEach((row, i) => {
    const s = row.reduce((a, v) => a + Math.abs(v), 0);
    if (s > best) {
      best = s;
      start = i;
    }
  });
  let index = start;
  // The full shape at the chosen line: H of every response (x, y, z at each
  // accelerometer) from the run's FRF item, when it has one on the same lines.
  let full = null;
  const fromFrf = (line) => {
    if (!line) return null;
    const rows = line.meta?.rows || [];
    const rec = line.arrays?.receptance_m_per_n;
    if (!rows.length || !isComplex(rec)) return null;
    const amp = {};
    rows.forEach((r, k) => {
      const p = xs.findIndex((x) => Math.abs(x - r.x_m) < 1e-9);
      if (p < 0 || !r.direction) return;
      amp[r.direction] ??= { re: xs.map(() => 0), im: xs.map(() => 0) };
      amp[r.direction].re[p] = rec.re[k][0];
      amp[r.direction].im[p] = rec.im[k][0];
    });
    return Object.keys(amp).length ? amp : null;
  };
  const viewsOf = (amp) => ["x", "z", "y", "xz", "xy"].filter((v) => [...v].every((c) => amp[c]));
  const viewer = shapeViewer(card, {
    itemName: item.name,
    kind: "ods",
    supports: rigSupports(ctx.run?.spec?.model),
    defaultView: direction,
    getShape: () => (full
      ? {
          xs,
          // Re(H e^{i phi}) of the receptance at this line, every direction measured.
          amp: full,
          views: viewsOf(full),
          defaultView: direction,
          title: `ODS at ${fmt(f[index], 5)} Hz`,
          quantity: "Re(H·e^iφ)",
          unit: "m/N",
        }
      : {
          xs,
          // Paper Eq. 3: the ODS is Im(H) in the excited direction; as a
          // standing wave it is drawn as Im(H) cos(phi).
          amp: { [direction]: { re: values[index], im: values[index].map(() => 0) } },
          views: [direction],
          title: `ODS at ${fmt(f[index], 5)} Hz`,
          quantity: `Im(H) in ${direction}`,
          unit: unit || "m/N",
        }),
  });
  let asked = 0;
  const picker = frequencyPicker(f, peaks, async (i) => {
    index = i;
    const mine = ++asked;
    full = null;
    if (ctx.frfLine) {
      try {
        const line = await ctx.frfLine(i, f[i]);
        if (mine !== asked) return;
        full = fromFrf(line);
      } catch {
        full = null; // the Im(H) shape of the ODS item is drawn instead
      }
    }
    viewer.refresh();
  }, start);
  card.querySelector(".controls").before(picker.el, h("p.help", {}, `The operating deflection shape at one frequency: the receptance H of every accelerometer in x, y and z to the impact in ${direction} (paper Eq. 3 plots its imaginary part), drawn on the rail; type a frequency or choose a peak, pick the components, then Play animates it over one cycle of phase with fixed axes.`));
  picker.pick(f[start], peaks.length > 0);
}

// ---------------------------------------------------------------- modes
function renderModes(card, item, ctx = {}) {
  const f = item.arrays.frequency_hz;
  const families = item.meta?.families || [];
  const components = item.meta?.energy_components || ["longitudinal", "vertical", "lateral", "torsion"];
  const fractions = item.arrays.energy_fractions || [];
  const xs = item.arrays.positions_m;
  const shapes = item.arrays.shapes;
  // The modal damping ratio the study used for every mode (FRFs by modal superposition).
  const zeta = item.meta?.modal_damping_ratio ?? ctx.run?.spec?.modal_damping_ratio;
  const famSel = select([["", "all families"], ...unique(families).filter(Boolean).map((x) => [x, x])], "");
  const tbody = h("tbody");
  const table = h(
    "table.data.modes",
    { role: "grid", "aria-label": "Modes: arrow keys move, the chosen mode is drawn" },
    h("thead", {}, h("tr", {}, h("th", { scope: "col" }, "#"), h("th", { scope: "col" }, "frequency (Hz)"), h("th", { scope: "col" }, "damping ζ (%)"), h("th", { scope: "col" }, "family"),
      ...components.map((c) => h("th", { scope: "col", title: `share of the strain and kinetic energy in ${c} motion, %` }, `${c.slice(0, 4)}. (%)`)))),
    tbody,
  );
  let current = 0;
  const defaultView = { longitudinal: "x", vertical: "z", lateral: "y", torsion: "y" };
  const viewer = shapes
    ? shapeViewer(card, {
        itemName: item.name,
        kind: "mode-shape",
        supports: rigSupports(ctx.run?.spec?.model),
        getShape: () => ({
          xs,
          amp: Object.fromEntries(["x", "y", "z"].map((c, k) => [c, { re: shapes[current].map((p) => p[k]), im: xs.map(() => 0) }])),
          views: ["x", "z", "y", "xz", "xy"],
          defaultView: defaultView[families[current]] || "xz",
          title: `Mode ${current + 1}: ${fmt(f[current], 5)} Hz${families[current] ? `, ${families[current]}` : ""}`,
          quantity: "mode shape",
          unit: "m/√kg",
        }),
      })
    : null;
  const rowsShown = () => [...tbody.children].filter((tr) => !tr.hidden);
  const show = (i, focus = false) => {
    current = i;
    for (const tr of tbody.children) {
      const on = Number(tr.dataset.index) === i;
      tr.classList.toggle("selected", on);
      tr.setAttribute("aria-selected", on ? "true" : "false");
      // One tab stop for the whole table (roving tabindex): Tab leaves it, arrows move in it.
      tr.tabIndex = on ? 0 : -1;
      if (on && focus) tr.focus();
    }
    viewer?.refresh();
  };
  const onKey = (e) => {
    const visible = rowsShown();
    const at = visible.findIndex((tr) => Number(tr.dataset.index) === current);
    let next = null;
    if (e.key === "ArrowDown") next = visible[Math.min(visible.length - 1, at + 1)];
    else if (e.key === "ArrowUp") next = visible[Math.max(0, at - 1)];
    else if (e.key === "Home") next = visible[0];
    else if (e.key === "End") next = visible[visible.length - 1];
    else if (e.key === "PageDown") next = visible[Math.min(visible.length - 1, at + 10)];
    else if (e.key === "PageUp") next = visible[Math.max(0, at - 10)];
    else if (e.key === "Enter" || e.key === " ") next = e.currentTarget;
    if (!next) return;
    e.preventDefault();
    show(Number(next.dataset.index), true);
  };
  f.forEach((freq, i) => {
    tbody.append(h(
      "tr",
      { tabindex: -1, dataset: { index: i, family: families[i] || "" }, onclick: () => show(i, true), onkeydown: onKey },
      h("td", {}, i + 1),
      h("td.num", {}, fmt(freq, 5)),
      h("td.num", {}, zeta !== undefined ? fmt(100 * zeta, 3) : ""),
      h("td", {}, families[i] || ""),
      ...components.map((_, k) => h("td.num", {}, fractions[i] ? (100 * fractions[i][k]).toFixed(1) : "")),
    ));
  });
  const count = h("span.help", {}, "");
  famSel.addEventListener("change", () => {
    for (const tr of tbody.children) tr.hidden = Boolean(famSel.value) && tr.dataset.family !== famSel.value;
    const visible = rowsShown();
    count.textContent = `${visible.length} of ${f.length} modes`;
    if (visible.length && !visible.some((tr) => Number(tr.dataset.index) === current)) show(Number(visible[0].dataset.index));
  });
  count.textContent = `${f.length} modes`;
  const help = h("p.help", {}, "Click a mode, or Tab into the table and use ↑ ↓ (Home, End, Page Up/Down) to step through the modes; the shape is drawn on the rail.");
  const layout = h("div.modes-table", {}, h("div.controls", {}, labelled(famSel, "Family"), count), help, h("div.table-scroll", {}, table));
  if (viewer) card.querySelector(".controls").before(layout);
  else card.append(layout);
  if (f.length) show(0);
}

// ---------------------------------------------------------------- signals
const BAND_RE = /_?(band_?passed|bandpass|bp|band|filtered)(_\d+_\d+(_?mm)?)?(?=_|$)/;

/** Columns grouped so that a raw signal and its band-passed version share a plot. */
export function signalGroups(item) {
  const axis = item.meta?.axis || (item.arrays.x_m ? "x_m" : Object.keys(item.arrays)[0]);
  const n = item.arrays[axis]?.length;
  const columns = (item.meta?.columns || Object.keys(item.arrays)).filter(
    (k) => k !== axis && Array.isArray(item.arrays[k]) && item.arrays[k].length === n && !Array.isArray(item.arrays[k][0]),
  );
  const groups = new Map();
  for (const col of columns) {
    const band = BAND_RE.test(col);
    const stem = col.replace(BAND_RE, "");
    if (!groups.has(stem)) groups.set(stem, { stem, raw: [], band: [] });
    groups.get(stem)[band ? "band" : "raw"].push(col);
  }
  return { axis, groups: [...groups.values()] };
}

/** The x-axis title of a signals item, from its own axis name (meta.axis). */
export function signalAxisTitle(item) {
  const axis = item.meta?.axis || (item.arrays?.x_m ? "x_m" : "time_s");
  return axis === "x_m" ? "wheel position along the rail (m)" : axis === "time_s" ? "time (s)" : withUnit(axis);
}

function renderSignals(card, item) {
  const { axis, groups } = signalGroups(item);
  const x = item.arrays[axis];
  const xTitle = signalAxisTitle(item);
  // 2-D columns (e.g. wear across the running band, rows over y_m) as maps.
  for (const [name, value] of Object.entries(item.arrays)) {
    if (!Array.isArray(value) || !Array.isArray(value[0]) || value[0].length !== x.length) continue;
    const yKey = Object.keys(item.arrays).find((k) => k !== axis && k !== name && Array.isArray(item.arrays[k]) && item.arrays[k].length === value.length && !Array.isArray(item.arrays[k][0]));
    const y = yKey ? item.arrays[yKey].map((v) => (yKey.endsWith("_m") ? v * 1000 : v)) : value.map((_, i) => i + 1);
    const plot = plotDiv("signal-map", item.name, nameUnit(name).label);
    card.append(plot);
    draw(plot, [{ x, y, z: value, type: "heatmap", colorscale: "Viridis", name: withUnit(name), showscale: true, colorbar: { title: { text: withUnit(name), side: "right" } } }], {
      title: { text: `${nameUnit(name).label.replace(/^./, (c) => c.toUpperCase())} map` },
      xaxis: { title: { text: xTitle } },
      yaxis: { title: { text: yKey ? (yKey.endsWith("_m") ? `${nameUnit(yKey).label} across the rail (mm)` : withUnit(yKey)) : "row" } },
      showlegend: false,
    });
  }
  if (groups.length <= 4) {
    for (const g of groups) {
      const plot = plotDiv("signals", item.name, nameUnit(g.stem).label);
      card.append(plot);
      drawSignalGroup(plot, item, g, x, xTitle);
    }
    return;
  }
  // Many signals (e.g. one per accelerometer): two panels, each with a choice.
  const panels = h("div.plot-row");
  card.append(panels);
  // Both panels exist before the first draw, so that each is sized to its column.
  const updates = [0, 1].map((start) => {
    const sel = select(groups.map((g, i) => [i, nameUnit(g.stem).label]), start);
    const plot = plotDiv("signals", item.name, "signal");
    panels.append(h("div", {}, h("div.controls", {}, labelled(sel, "Signal")), plot));
    const update = () => drawSignalGroup(plot, item, groups[Number(sel.value)], x, xTitle);
    sel.addEventListener("change", update);
    return update;
  });
  updates.forEach((update) => update());
}

function drawSignalGroup(plot, item, g, x, xTitle) {
  {
    const { label, unit } = nameUnit(g.stem);
    plot.dataset.column = g.stem;
    const traces = [];
    g.raw.forEach((col, i) => traces.push({ x, y: item.arrays[col], type: "scatter", mode: "lines", name: `${nameUnit(col).label} (raw)`, line: { color: color(i), width: 1 } }));
    g.band.forEach((col, i) =>
      traces.push({ x, y: item.arrays[col], type: "scatter", mode: "lines", name: `${nameUnit(col.replace(BAND_RE, "")).label} (20–80 mm band-passed)`, yaxis: g.raw.length ? "y2" : "y", line: { color: color(i + 3), width: 1.5 } }),
    );
    const u = unit ? ` (${unit})` : "";
    const layout = {
      title: { text: label.replace(/^./, (c) => c.toUpperCase()) },
      xaxis: { title: { text: xTitle } },
      yaxis: { title: { text: `${label}${u}${g.raw.length ? "" : ", band-passed"}` } },
    };
    // The band-passed signal is a small ripple around zero: its own axis keeps it readable.
    if (g.raw.length && g.band.length) {
      layout.yaxis2 = { title: { text: `band-passed${u}` }, overlaying: "y", side: "right", showgrid: false };
      layout.margin = { l: 70, r: 70, t: 40, b: 110 };
    }
    draw(plot, traces, layout);
  }
}

// ---------------------------------------------------------------- spectrum
/**
 * Peaks per PSD column. meta.peaks is either a list (optionally naming its
 * "column") or an object keyed by signal ("longitudinal_force": [...]).
 */
export function spectrumPeaks(item, columns) {
  const out = new Map(columns.map((c) => [c, []]));
  const peaks = item.meta?.peaks;
  const columnFor = (key) => columns.find((c) => c.startsWith(`${key}_`)) || columns.find((c) => c.includes(key)) || columns[0];
  if (Array.isArray(peaks)) {
    for (const p of peaks) out.get(p.column && out.has(p.column) ? p.column : columns[0])?.push(p);
  } else if (peaks && typeof peaks === "object") {
    for (const [key, list] of Object.entries(peaks)) if (Array.isArray(list)) out.get(columnFor(key))?.push(...list.map((p) => ({ ...p, signal: key })));
  }
  return out;
}

/** Mode frequency lists in the meta ("longitudinal_modes_hz": [...]) for matching peaks. */
function modeLists(item) {
  return Object.entries(item.meta || {})
    .filter(([k, v]) => /_modes_hz$/.test(k) && Array.isArray(v))
    .map(([k, v]) => ({ family: k.replace(/_modes_hz$/, "").replace(/_/g, " "), values: v }));
}

function nearestMode(lists, freq) {
  let best = null;
  for (const { family, values } of lists) for (const f of values) if (!best || Math.abs(f - freq) < Math.abs(best.f - freq)) best = { f, family };
  return best;
}

function renderSpectrum(card, item, ctx) {
  const wl = item.arrays.wavelength_m;
  const columns = Object.keys(item.arrays).filter((k) => k !== "wavelength_m" && Array.isArray(item.arrays[k]) && item.arrays[k].length === wl.length && !Array.isArray(item.arrays[k][0]));
  const speed = item.meta?.speed_m_per_s ?? (ctx?.run?.spec?.speed_kmh ? ctx.run.spec.speed_kmh / 3.6 : null);
  const byColumn = spectrumPeaks(item, columns);
  const modes = modeLists(item);
  const xmm = wl.map((v) => v * 1000);
  const tableRows = [];
  // One plot per PSD: they have different units.
  const row = h("div.plot-grid");
  card.append(row);
  const jobs = columns.map((col, i) => {
    const plot = plotDiv("spectrum", item.name, nameUnit(col).label);
    plot.dataset.column = col;
    row.append(plot);
    return () => {
      const traces = [{ x: xmm, y: item.arrays[col], type: "scatter", mode: "lines", name: `${nameUnit(col).label}`, line: { color: color(i) } }];
      const px = [];
      const py = [];
      const pt = [];
      for (const p of byColumn.get(col) || []) {
        const lam = p.wavelength_m ?? (p.wavelength_mm !== undefined ? p.wavelength_mm / 1000 : undefined);
        if (lam === undefined) continue;
        let k = 0;
        for (let j = 1; j < wl.length; j++) if (Math.abs(wl[j] - lam) < Math.abs(wl[k] - lam)) k = j;
        const freq = p.frequency_hz ?? (speed ? speed / lam : undefined);
        const mode = p.mode_frequency_hz !== undefined ? { f: p.mode_frequency_hz, family: p.family || "" } : freq !== undefined ? nearestMode(modes, freq) : null;
        const modeText = p.mode ?? (mode ? `${fmt(mode.f, 4)} Hz ${mode.family}`.trim() : "");
        px.push(lam * 1000);
        py.push(p.psd ?? p.value ?? item.arrays[col][k]);
        pt.push(`${fmt(lam * 1000, 3)} mm${freq ? `, ${fmt(freq, 4)} Hz` : ""}`);
        tableRows.push([nameUnit(col).label, lam * 1000, freq, modeText]);
      }
      if (px.length) traces.push({ x: px, y: py, type: "scatter", mode: "markers+text", name: "dominant peaks", text: pt, textposition: "top right", cliponaxis: false, marker: { symbol: "triangle-down", size: 11, color: "#d62728" } });
      // The view opens on short pitch corrugation wavelengths (up to 200 mm,
      // or past the longest peak); Plotly's autoscale button shows it all.
      const xmax = Math.min(Math.max(...xmm), Math.max(200, 1.5 * Math.max(0, ...px)));
      // Linear PSD: the peaks stand out; a log axis would be ruled by the roll-off of the band-pass filter.
      const inView = item.arrays[col].filter((v, j) => Number.isFinite(v) && xmm[j] <= xmax);
      const top = Math.max(...(inView.length ? inView : item.arrays[col].filter(Number.isFinite)));
      draw(plot, traces, {
        title: { text: nameUnit(col).label.replace(/^./, (c) => c.toUpperCase()) },
        xaxis: { title: { text: "wavelength λ (mm)" }, range: [0, xmax] },
        yaxis: { title: { text: withUnit(col) }, range: [0, 1.18 * top], exponentformat: "power" },
        // The corrugation band of interest (20-80 mm) is shaded.
        shapes: [{ type: "rect", xref: "x", yref: "paper", x0: 20, x1: 80, y0: 0, y1: 1, fillcolor: "rgba(255,200,0,0.12)", line: { width: 0 } }],
      });
    };
  });
  jobs.forEach((job) => job());
  if (tableRows.length) {
    card.append(
      h("div.table-scroll", {}, h("table.data.peaks", {},
        h("caption", {}, `Dominant peaks (f = v / λ${speed ? `, v = ${fmt(speed, 4)} m/s` : ""}) and the nearest mode`),
        h("thead", {}, h("tr", {}, ...["signal", "wavelength (mm)", "frequency (Hz)", "matched mode"].map((t) => h("th", { scope: "col" }, t)))),
        h("tbody", {}, ...tableRows.map(([sig, lam, f, m]) => h("tr", {}, h("td", {}, sig), h("td.num", {}, fmt(lam, 4)), h("td.num", {}, f === undefined ? "" : fmt(f, 5)), h("td", {}, m))))),
      ),
    );
  }
}

// ---------------------------------------------------------------- table
export function tableRows(item) {
  if (Array.isArray(item.meta?.rows)) return item.meta.rows;
  return null;
}

function renderTable(card, item) {
  const rows = tableRows(item);
  if (!rows) {
    // The summary is the JSON that `railcorr run` prints, not an item
    // envelope; an item without rows shows its meta.
    const envelope = item.raw && "arrays" in item.raw && "meta" in item.raw;
    const data = envelope ? item.meta : item.raw || item.meta;
    card.append(summaryList(data));
    return;
  }
  if (!rows.length) {
    card.append(h("p.muted", {}, "(empty table)"));
    return;
  }
  const keys = unique(rows.flatMap((r) => Object.keys(r)));
  card.append(
    h(
      "div.table-scroll",
      {},
      h(
        "table.data",
        {},
        h("thead", {}, h("tr", {}, ...keys.map((k) => h("th", { scope: "col" }, withUnit(k))))),
        h("tbody", {}, ...rows.map((r) => h("tr", {}, ...keys.map((k) => h(typeof r[k] === "number" ? "td.num" : "td", {}, typeof r[k] === "object" && r[k] !== null ? JSON.stringify(r[k]) : fmt(r[k], 5)))))),
      ),
    ),
  );
  const numeric = keys.filter((k) => rows.every((r) => typeof r[k] === "number"));
  // Bars need a column that names each row (e.g. the constraint); a table of
  // peaks has none, and a bar per row would say nothing.
  const labelKey = keys.find((k) => !numeric.includes(k) && new Set(rows.map((r) => JSON.stringify(r[k]))).size === rows.length);
  if (rows.length < 2 || !numeric.length || !labelKey) return;
  const preferred = numeric.find((k) => /fluct/.test(k)) || numeric.find((k) => k !== labelKey) || numeric[0];
  const sel = select(numeric.map((k) => [k, withUnit(k)]), preferred);
  const plot = plotDiv("bars", item.name, "Bar chart");
  card.append(h("div.controls", {}, labelled(sel, "Quantity")), plot);
  const update = () => {
    const k = sel.value;
    const labels = rows.map((r, i) => (labelKey ? (typeof r[labelKey] === "object" ? JSON.stringify(r[labelKey]) : String(r[labelKey])) : String(i + 1)));
    draw(plot, [{ x: labels, y: rows.map((r) => r[k]), type: "bar", name: withUnit(k), marker: { color: color(0) } }], {
      title: { text: `${nameUnit(k).label} per ${labelKey ? nameUnit(labelKey).label : "row"}`.replace(/^./, (c) => c.toUpperCase()) },
      xaxis: { title: { text: labelKey ? withUnit(labelKey) : "row" }, type: "category" },
      yaxis: { title: { text: withUnit(k) } },
    });
  };
  sel.addEventListener("change", update);
  update();
}

export function summaryList(data) {
  const dl = h("dl.summary");
  for (const [k, v] of Object.entries(data || {})) {
    let value;
    if (Array.isArray(v) && v.every((x) => typeof x !== "object")) value = v.map((x) => fmt(x, 5)).join(", ");
    else if (v !== null && typeof v === "object") value = h("details", {}, h("summary", {}, Array.isArray(v) ? `${v.length} entries` : Object.keys(v).join(", ")), h("pre", {}, JSON.stringify(v, null, 2)));
    else value = fmt(v, 6);
    dl.append(h("dt", {}, withUnit(k)), h("dd", {}, value));
  }
  return dl;
}

const RENDERERS = { frf: renderFrf, ods: renderOds, modes: renderModes, signals: renderSignals, spectrum: renderSpectrum, table: renderTable };

/** Draw one result item (the JSON export of the API) into card. */
export function renderItem(card, rawItem, ctx = {}) {
  // ctx.entry is the listing entry ({name, type, formats}); the summary's JSON
  // is the bare summary, without the {name, type, meta, arrays} envelope.
  const entry = ctx.entry || {};
  const item = { arrays: {}, meta: {}, ...rawItem, name: rawItem.name || entry.name, type: entry.type || rawItem.type, raw: rawItem };
  if (item.meta === null || typeof item.meta !== "object") item.meta = {};
  const fn = RENDERERS[item.type];
  if (!fn) {
    card.append(h("p.muted", {}, `No view for result type "${item.type}"; use the downloads.`));
    return;
  }
  const fail = (err) => {
    console.error(err);
    card.append(h("p.error", {}, `This result could not be drawn: ${err.message}`));
  };
  try {
    const out = fn(card, item, ctx);
    if (out && typeof out.then === "function") return out.catch(fail);
  } catch (err) {
    fail(err);
  }
  return null;
}
