// Sign in with an API token; the token is checked against GET /api/me.
import { api, setToken, getToken } from "../api.js";
import { h } from "../util.js";

export async function render(view, ctx) {
  const input = h("input#token", { type: "password", name: "token", autocomplete: "current-password", required: true, spellcheck: "false", "aria-describedby": "token-help token-error" });
  const error = h("div.field-error#token-error", { role: "alert", hidden: !ctx.message }, ctx.message || "");
  const button = h("button", { type: "submit" }, "Sign in");
  const form = h(
    "form.card.login",
    { novalidate: true },
    h("h1", {}, "Sign in to RailCorr"),
    h("div.field", {}, h("label", { for: "token" }, "API token"), input,
      h("div.help#token-help", {}, "Paste the token your team administrator gave you (the embedded service writes the first one to DATA_DIR/token). It is kept only in this browser tab.")),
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
      await api("/me", { token });
      setToken(token);
      ctx.onSignedIn();
      ctx.go(ctx.query.get("next") || "/queue");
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
  if (getToken()) form.append(h("p.help", {}, "You are already signed in; signing in again replaces the token."));
  input.focus();
}
