// Result views, chosen by the item TYPE (worker/railcorr/results.py), so that
// a new item of a known type is drawn without changes here.
//
// Every plot gets axis titles with units and a legend. Plots are Plotly divs
// with the class "plot" and data-item / data-kind attributes (the end-to-end
// tests read their .data).

import { h, fmt, nameUnit, withUnit, isComplex, newId } from "./util.js";

const PLOT_CONFIG = { responsive: true, displaylogo: false, modeBarButtonsToRemove: ["lasso2d", "select2d"] };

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
  return window.Plotly.react(div, traces, full, PLOT_CONFIG);
}

const SEQ = ["#1f77b4", "#d62728", "#2ca02c", "#ff7f0e", "#9467bd", "#8c564b", "#e377c2", "#17becf", "#7f7f7f", "#bcbd22"];
export const color = (i) => SEQ[i % SEQ.length];

// ---------------------------------------------------------------- helpers
function complexRow(value, row) {
  if (isComplex(value)) {
    const re = Array.isArray(value.re[0]) ? value.re[row] : value.re;
    const im = Array.isArray(value.im[0]) ? value.im[row] : value.im;
    return { re, im };
  }
  const re = Array.isArray(value[0]) ? value[row] : value;
  return { re, im: re.map(() => 0) };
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
    const c = Array.isArray(item.arrays.coherence[0]) ? item.arrays.coherence[row] : item.arrays.coherence;
    coherence = c.filter((_, i) => keep[i]);
  }
  return { x, mag, phase, coherence };
}

function rowsOf(item) {
  const rows = item.meta?.rows;
  if (Array.isArray(rows) && rows.length) return rows;
  const key = Object.keys(item.arrays).find((k) => k.startsWith("receptance"));
  const value = item.arrays[key];
  const n = isComplex(value) ? (Array.isArray(value.re[0]) ? value.re.length : 1) : 1;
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
function renderFrf(card, item) {
  const rows = rowsOf(item);
  const positions = unique(rows.map((r) => r.position));
  const directions = unique(rows.map((r) => r.direction));
  const ref = item.meta?.reference;
  const posSel = select(positions.map((p) => [p, `position ${p}`]), ref?.position ?? positions[0]);
  const dirSel = select(directions.map((d) => [d, d ? `${d} (${{ x: "longitudinal", y: "lateral", z: "vertical" }[d] || d})` : "—"]), ref?.direction ?? directions[0]);
  const mag = plotDiv("frf-magnitude", item.name, "FRF magnitude");
  const phase = plotDiv("frf-phase", item.name, "FRF phase");
  const coh = item.arrays.coherence ? plotDiv("frf-coherence", item.name, "Coherence") : null;
  const refText = ref ? `Excitation at position ${ref.position} in ${ref.direction}${ref.x_m !== undefined ? ` (x = ${fmt(ref.x_m, 4)} m)` : ""}.` : "";
  card.append(
    h("div.controls", {}, labelled(posSel, "Response position"), labelled(dirSel, "Direction"), h("span.help", {}, refText)),
    mag,
    h("div.plot-row", {}, phase, coh),
  );
  const update = () => {
    let index = rows.findIndex((r) => String(r.position) === posSel.value && String(r.direction) === dirSel.value);
    if (index < 0) index = rows.findIndex((r) => String(r.position) === posSel.value);
    if (index < 0) index = 0;
    const columns = frfColumns(item);
    const curves = columns.map((col) => frfCurves(item, index, col));
    const c = curves[0];
    const label = rowLabel(rows[index]);
    const nameOf = (k) => (columns.length > 1 ? `${label}: ${nameUnit(columns[k]).label}` : label);
    const name = label;
    draw(mag, curves.map((cc, k) => ({ x: cc.x, y: cc.mag, type: "scatter", mode: "lines", name: nameOf(k), line: { color: color(k), dash: k ? "dash" : "solid" } })), {
      title: { text: "Receptance magnitude" },
      xaxis: { title: { text: "frequency (Hz)" }, type: "log" },
      yaxis: { title: { text: "|H| (dB re 1 m/N)" } },
    });
    draw(phase, curves.map((cc, k) => ({ x: cc.x, y: cc.phase, type: "scatter", mode: "lines", name: nameOf(k), line: { color: color(k), dash: k ? "dash" : "solid" } })), {
      title: { text: "Phase" },
      xaxis: { title: { text: "frequency (Hz)" }, type: "log" },
      yaxis: { title: { text: "phase (°)" }, range: [-180, 180], dtick: 90 },
    });
    if (coh) {
      draw(coh, [{ x: c.x, y: c.coherence, type: "scatter", mode: "lines", name, line: { color: color(2) } }], {
        title: { text: "Coherence" },
        xaxis: { title: { text: "frequency (Hz)" }, type: "log" },
        yaxis: { title: { text: "coherence γ² (-)" }, range: [0, 1.05] },
      });
    }
  };
  posSel.addEventListener("change", update);
  dirSel.addEventListener("change", update);
  update();
}

// ---------------------------------------------------------------- ods
function renderOds(card, item) {
  const f = item.arrays.frequency_hz;
  const xs = item.arrays.positions_m;
  const key = Object.keys(item.arrays).find((k) => k.startsWith("values")) || "values_m_per_n";
  const values = item.arrays[key];
  const { unit } = nameUnit(key);
  // Start at the strongest response: that is where an ODS is worth looking at.
  let start = 0;
  let best = -1;
  values.forEach((row, i) => {
    const s = row.reduce((a, v) => a + Math.abs(v), 0);
    if (s > best) {
      best = s;
      start = i;
    }
  });
  const slider = h("input", { type: "range", min: 0, max: f.length - 1, step: 1, value: start, "aria-valuetext": "" });
  const readout = h("output.readout", {});
  const play = h("button.secondary", { type: "button", "aria-pressed": "false" }, "▶ Play");
  const plot = plotDiv("ods", item.name, "Operational deflection shape");
  const dir = item.meta?.direction ? ` in ${item.meta.direction}` : "";
  card.append(h("div.controls", {}, labelled(slider, "Frequency"), readout, play), plot);
  let timer = null;
  const update = () => {
    const i = Number(slider.value);
    const text = `${fmt(f[i], 5)} Hz`;
    readout.textContent = text;
    slider.setAttribute("aria-valuetext", text);
    // Read-out positions need not be listed in order along the rail.
    const order = xs.map((_, k) => k).sort((a, b) => xs[a] - xs[b]);
    draw(
      plot,
      [
        {
          x: order.map((k) => xs[k]),
          y: order.map((k) => values[i][k]),
          type: "scatter",
          mode: "lines+markers",
          name: `Im(H)${dir} at ${text}`,
          text: order.map((k) => `position ${k + 1}`),
          line: { color: color(0) },
        },
      ],
      {
        title: { text: `ODS at ${text}` },
        xaxis: { title: { text: "position along the rail (m)" } },
        yaxis: { title: { text: `Im(receptance) (${unit || "m/N"})` }, zeroline: true },
        transition: { duration: 0 },
      },
    );
  };
  const stop = () => {
    clearInterval(timer);
    timer = null;
    play.textContent = "▶ Play";
    play.setAttribute("aria-pressed", "false");
  };
  play.addEventListener("click", () => {
    if (timer) return stop();
    play.textContent = "❚❚ Pause";
    play.setAttribute("aria-pressed", "true");
    timer = setInterval(() => {
      if (!plot.isConnected) return stop();
      slider.value = (Number(slider.value) + 1) % f.length;
      update();
    }, 120);
  });
  slider.addEventListener("input", update);
  update();
}

// ---------------------------------------------------------------- modes
function renderModes(card, item) {
  const f = item.arrays.frequency_hz;
  const families = item.meta?.families || [];
  const components = item.meta?.energy_components || ["longitudinal", "vertical", "lateral", "torsion"];
  const fractions = item.arrays.energy_fractions || [];
  const xs = item.arrays.positions_m;
  const shapes = item.arrays.shapes;
  const plot = shapes ? plotDiv("mode-shape", item.name, "Mode shape") : null;
  const tbody = h("tbody");
  const table = h(
    "table.data.modes",
    {},
    h("thead", {}, h("tr", {}, h("th", { scope: "col" }, "#"), h("th", { scope: "col" }, "frequency (Hz)"), h("th", { scope: "col" }, "family"),
      ...components.map((c) => h("th", { scope: "col", title: `share of the strain and kinetic energy in ${c} motion, %` }, `${c.slice(0, 4)}. (%)`)))),
    tbody,
  );
  const show = (i) => {
    for (const tr of tbody.children) tr.classList.toggle("selected", Number(tr.dataset.index) === i);
    if (!plot) return;
    const shape = shapes[i];
    const order = xs.map((_, k) => k).sort((a, b) => xs[a] - xs[b]);
    const traces = ["x", "y", "z"].map((axis, k) => ({
      x: order.map((j) => xs[j]),
      y: order.map((j) => shape[j][k]),
      type: "scatter",
      mode: "lines+markers",
      name: `${axis} (${{ x: "longitudinal", y: "lateral", z: "vertical" }[axis]})`,
      line: { color: color(k) },
    }));
    draw(plot, traces, {
      title: { text: `Mode ${i + 1}: ${fmt(f[i], 5)} Hz${families[i] ? `, ${families[i]}` : ""}` },
      xaxis: { title: { text: "position along the rail (m)" } },
      yaxis: { title: { text: "mode shape (m/√kg)" } },
    });
  };
  f.forEach((freq, i) => {
    const tr = h(
      "tr",
      { tabindex: 0, dataset: { index: i }, onclick: () => show(i), onkeydown: (e) => (e.key === "Enter" || e.key === " ") && (e.preventDefault(), show(i)) },
      h("td", {}, i + 1),
      h("td.num", {}, fmt(freq, 5)),
      h("td", {}, families[i] || ""),
      ...components.map((_, k) => h("td.num", {}, fractions[i] ? (100 * fractions[i][k]).toFixed(1) : "")),
    );
    tbody.append(tr);
  });
  card.append(h("p.help", {}, `${f.length} modes; click a row (or press Enter on it) to draw its shape.`), h("div.modes-layout", {}, h("div.table-scroll", {}, table), plot));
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

function renderSignals(card, item) {
  const { axis, groups } = signalGroups(item);
  const x = item.arrays[axis];
  const xTitle = axis === "x_m" ? "wheel position along the rail (m)" : axis === "time_s" ? "time (s)" : withUnit(axis);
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
  try {
    fn(card, item, ctx);
  } catch (err) {
    console.error(err);
    card.append(h("p.error", {}, `This result could not be drawn: ${err.message}`));
  }
}
