// Sign in with an API token. The server turns it into a session cookie
// (POST /api/session), so the sign-in lasts across tabs and deep links; after
// it the user lands on the page first asked for (?next=).
import { signIn } from "../api.js";
import { h } from "../util.js";

/** A safe "next" target: a route of this dashboard, never another site. */
export function safeNext(next) {
  return typeof next === "string" && next.startsWith("/") && !next.startsWith("//") && next !== "/login" && !next.startsWith("/login?") ? next : "/queue";
}

export async function render(view, ctx) {
  const input = h("input#token", { type: "password", name: "token", autocomplete: "current-password", required: true, spellcheck: "false", "aria-describedby": "token-help token-error" });
  const error = h("div.field-error#token-error", { role: "alert", hidden: !ctx.message }, ctx.message || "");
  const button = h("button", { type: "submit" }, "Sign in");
  const next = safeNext(ctx.query.get("next"));
  const form = h(
    "form.card.login",
    { novalidate: true },
    h("h1", {}, "Sign in to RailCorr"),
    next !== "/queue" ? h("p.help", {}, `After signing in you go on to ${next.replace(/^\//, "")}.`) : null,
    h("div.field", {}, h("label", { for: "token" }, "API token"), input,
      h("div.help#token-help", {}, "Paste the token your team administrator gave you (the embedded service writes the first one to DATA_DIR/token). This browser then stays signed in until you sign out or the session expires.")),
    error,
    button,
  );
  form.addEventListener("submit", async (event) => {
    event.preventDefault();
    const token = input.value.trim();
    if (!token) {
      error.textContent = "Enter a token.";
      error.hidden = false;
      input.focus();
      return;
    }
    button.disabled = true;
    error.hidden = true;
    try {
      const me = await signIn(token);
      input.value = "";
      ctx.onSignedIn(me);
      ctx.go(next);
    } catch (err) {
      error.textContent =
        err.status === 401
          ? "This token is wrong or has expired. Check that you copied all of it, or ask for a new one."
          : `Could not sign in: ${err.message}`;
      error.hidden = false;
      input.setAttribute("aria-invalid", "true");
      input.focus();
    } finally {
      button.disabled = false;
    }
  });
  view.append(form);
  input.focus();
}
