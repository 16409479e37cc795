// The dashboard shell: a hash router over the pages, the signed-in user, and
// the redirect to sign-in when the server refuses the token.

import { api, clearToken, getToken, setUnauthorizedHandler } from "./api.js";
import { h } from "./util.js";
import * as login from "./pages/login.js";
import * as newStudy from "./pages/new-study.js";
import * as queue from "./pages/queue.js";
import * as run from "./pages/run.js";
import * as archive from "./pages/archive.js";
import * as compare from "./pages/compare.js";
import * as sweep from "./pages/sweep.js";

const view = document.getElementById("view");
const nav = document.getElementById("nav");
const who = document.getElementById("who");
let cleanup = null;
let loginMessage = "";

const ROUTES = [
  [/^\/login$/, login, "login"],
  [/^\/new$/, newStudy, "new"],
  [/^\/queue$/, queue, "queue"],
  [/^\/runs\/([^/]+)$/, run, "queue"],
  [/^\/sweeps\/([^/]+)$/, sweep, "queue"],
  [/^\/archive$/, archive, "archive"],
  [/^\/compare$/, compare, "archive"],
];

function parseHash() {
  const raw = location.hash.replace(/^#/, "") || "/queue";
  const [path, qs] = raw.split("?");
  return { path, query: new URLSearchParams(qs || "") };
}

export function go(path) {
  location.hash = `#${path}`;
}

setUnauthorizedHandler((detail) => {
  clearToken();
  loginMessage = `The server refused your token (${typeof detail === "string" ? detail : "invalid or expired token"}). Sign in again.`;
  go("/login");
});

async function showUser() {
  try {
    const me = await api("/me");
    document.getElementById("who-name").textContent = `${me.user} · team ${me.team}`;
  } catch {
    /* a 401 is handled by the redirect */
  }
}

async function route() {
  if (cleanup) {
    try {
      cleanup();
    } catch (err) {
      console.warn(err);
    }
    cleanup = null;
  }
  const { path, query } = parseHash();
  const signedIn = Boolean(getToken());
  if (!signedIn && path !== "/login") return go("/login");
  nav.hidden = !signedIn;
  who.hidden = !signedIn;
  const match = ROUTES.map(([re, page, tab]) => [path.match(re), page, tab]).find(([m]) => m);
  for (const a of nav.querySelectorAll("a")) {
    if (match && a.dataset.route === match[2]) a.setAttribute("aria-current", "page");
    else a.removeAttribute("aria-current");
  }
  view.replaceChildren();
  if (!match) {
    view.append(h("h1", {}, "Not found"), h("p", {}, "This page does not exist. ", h("a", { href: "#/queue" }, "Go to the queue.")));
    return;
  }
  const [m, page] = match;
  const ctx = { params: m.slice(1), query, go, message: loginMessage, onSignedIn: showUser };
  loginMessage = "";
  try {
    cleanup = (await page.render(view, ctx)) || null;
  } catch (err) {
    console.error(err);
    if (err.status !== 401) view.append(h("p.error", { role: "alert" }, `This page could not be loaded: ${err.message}`));
  }
}

document.getElementById("sign-out").addEventListener("click", () => {
  clearToken();
  loginMessage = "You are signed out.";
  go("/login");
});

window.addEventListener("hashchange", route);
if (getToken()) showUser();
route();
