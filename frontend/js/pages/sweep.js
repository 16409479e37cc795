// A sweep: its grid points with their runs, and the design chart of a scalar
// result against a grid parameter.
import { api, subscribe } from "../api.js";
import { h, shortId, withUnit, nameUnit, fmt } from "../util.js";
import { plotDiv, draw, color } from "../plots.js";

/** The table column of a grid parameter ("grid.PATH" in the service's table, else PATH). */
function columnOf(table, key) {
  return table.some((r) => `grid.${key}` in r) ? `grid.${key}` : key;
}

export async function render(view, ctx) {
  const id = ctx.params[0];
  const head = h("div.page-head");
  const chartCard = h("section.card", { "aria-label": "Design chart" });
  const points = h("section.card", { "aria-label": "Grid points" });
  view.append(head, chartCard, points);
  const xSel = h("select#sweep-x");
  const ySel = h("select#sweep-y");
  const plot = plotDiv("design-chart", "sweep", "Design chart");
  chartCard.append(h("h2", {}, "Design chart"), h("div.controls", {}, h("div.control", {}, h("label", { for: "sweep-x" }, "Parameter"), xSel), h("div.control", {}, h("label", { for: "sweep-y" }, "Result"), ySel)), plot);
  let sweep = null;
  async function load() {
    sweep = await api(`/sweeps/${encodeURIComponent(id)}`);
    const done = sweep.points.filter((p) => p.status === "succeeded").length;
    head.replaceChildren(h("h1", {}, "Sweep ", h("span.muted", {}, shortId(sweep.id))), h("span.badge", { dataset: { status: sweep.status } }, sweep.status), h("span", {}, `${done} / ${sweep.points.length} points done`));
    points.replaceChildren(h("h2", {}, "Grid points"), h("div.table-scroll", {}, h("table.data", {},
      h("thead", {}, h("tr", {}, ...Object.keys(sweep.spec.grid || {}).map((k) => h("th", { scope: "col" }, k)), h("th", { scope: "col" }, "Run"), h("th", { scope: "col" }, "State"))),
      h("tbody", {}, ...sweep.points.map((p) => h("tr", {}, ...Object.keys(sweep.spec.grid || {}).map((k) => h("td", {}, fmt(p.assignment[k], 5))),
        h("td", {}, p.run_id ? h("a", { href: `#/runs/${p.run_id}` }, shortId(p.run_id)) : ""), h("td", {}, h(`span.badge.status-${p.status}`, {}, p.status))))))));
    const table = sweep.table || [];
    const gridKeys = Object.keys(sweep.spec.grid || {}).map((k) => columnOf(table, k));
    const allKeys = [...new Set(table.flatMap((r) => Object.keys(r)))].filter((k) => !gridKeys.includes(k) && k !== "run_id" && table.some((r) => typeof r[k] === "number"));
    // Results that do not change over the grid say nothing in a design chart.
    const varying = allKeys.filter((k) => new Set(table.map((r) => r[k])).size > 1);
    const resultKeys = varying.length ? varying : allKeys;
    const keepX = xSel.value;
    const keepY = ySel.value;
    xSel.replaceChildren(...gridKeys.map((k) => h("option", { value: k }, k.replace(/^grid\./, ""))));
    ySel.replaceChildren(...resultKeys.map((k) => h("option", { value: k }, withUnit(k))));
    if (keepX) xSel.value = keepX;
    if (keepY && resultKeys.includes(keepY)) ySel.value = keepY;
    else {
      // Prefer a result over an echo of the input ("model.*") or bookkeeping.
      const results = resultKeys.filter((k) => !/^model\.|wall_time|count_check|^grid\./.test(k));
      ySel.value = results.find((k) => /fluct/.test(k)) || results.find((k) => /frequency|_hz$/.test(k)) || results.find((k) => /count/.test(k)) || results[0] || resultKeys[0] || "";
    }
    drawChart();
  }
  function drawChart() {
    const table = sweep.table || [];
    const x = xSel.value;
    const y = ySel.value;
    if (!x || !y || !table.length) {
      Plotly.purge(plot);
      plot.replaceChildren(h("p.muted", {}, "The chart appears when grid points have finished."));
      return;
    }
    plot.querySelector("p")?.remove();
    const gridKeys = Object.keys(sweep.spec.grid || {}).map((k) => columnOf(table, k));
    const other = gridKeys.filter((k) => k !== x);
    // One curve per combination of the other grid parameters.
    const series = new Map();
    for (const r of table) {
      const label = other.map((k) => `${k.replace(/^grid\./, "")} = ${r[k]}`).join(", ") || withUnit(y);
      if (!series.has(label)) series.set(label, []);
      series.get(label).push(r);
    }
    const numericX = table.every((r) => typeof r[x] === "number");
    const xs = table.map((r) => r[x]).filter((v) => typeof v === "number" && v > 0);
    const logX = numericX && xs.length === table.length && Math.max(...xs) / Math.min(...xs) > 50;
    const traces = [...series.entries()].map(([label, rows], i) => {
      rows.sort((a, b) => (numericX ? a[x] - b[x] : 0));
      return { x: rows.map((r) => r[x]), y: rows.map((r) => r[y]), type: numericX ? "scatter" : "bar", mode: "lines+markers", name: label, marker: { color: color(i) }, line: { color: color(i) } };
    });
    draw(plot, traces, {
      title: { text: `${nameUnit(y).label} against ${nameUnit(x.split(".").pop()).label}` },
      xaxis: { title: { text: withUnit(x.split(".").pop()) }, type: logX ? "log" : numericX ? "linear" : "category" },
      yaxis: { title: { text: withUnit(y) } },
    });
  }
  xSel.addEventListener("change", drawChart);
  ySel.addEventListener("change", drawChart);
  await load();
  let pending = null;
  const reloadSoon = () => {
    if (pending) return;
    pending = setTimeout(() => {
      pending = null;
      load().catch(() => {});
    }, 500);
  };
  // Re-read when the stream (re)opens: points that finished between the
  // first load and the connection send no event of their own.
  const close = subscribe(
    "/events",
    (run) => run.sweep_id === id && reloadSoon(),
    (state) => state === "open" && reloadSoon(),
  );
  return () => {
    close();
    clearTimeout(pending);
  };
}
