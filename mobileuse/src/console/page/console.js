// The MobileUse console page: plain JavaScript, no framework. Every request carries the
// console's token when the page was opened with ?token=...
"use strict";

const token = new URLSearchParams(location.search).get("token");

/** `path` with the token, when there is one. */
function withToken(path) {
  if (!token) return path;
  return path + (path.includes("?") ? "&" : "?") + "token=" + encodeURIComponent(token);
}

/** JSON from the console; throws an Error with the console's own message. */
async function api(path, options) {
  const response = await fetch(withToken(path), options);
  const body = await response.json().catch(() => ({}));
  if (!response.ok) throw new Error(body.error || response.status + " " + response.statusText);
  return body;
}

function el(tag, attrs, ...children) {
  const node = document.createElement(tag);
  for (const [name, value] of Object.entries(attrs || {})) {
    if (name === "class") node.className = value;
    else node.setAttribute(name, value);
  }
  for (const child of children) {
    if (child !== null && child !== undefined) {
      node.append(child instanceof Node ? child : String(child));
    }
  }
  return node;
}

function showError(id, error) {
  const node = document.getElementById(id);
  node.textContent = error ? String(error.message || error) : "";
  node.hidden = !error;
}

// ---- phones ------------------------------------------------------------------------

let phones = [];

async function loadPhones() {
  try {
    phones = await api("/api/devices");
    showError("phones-error", null);
  } catch (error) {
    showError("phones-error", error);
    return;
  }
  const box = document.getElementById("phones");
  box.replaceChildren();
  if (phones.length === 0) {
    box.append(el("p", { class: "muted" },
      "No phone is served: start a device bridge (`mobileuse up` starts one) and check `adb devices`."));
  }
  for (const phone of phones) {
    const src = withToken("/api/devices/" + encodeURIComponent(phone.serial) + "/screen") +
      (token ? "&" : "?") + "t=" + Date.now();
    box.append(el("div", { class: "phone", "data-serial": phone.serial },
      el("img", { src, alt: "screen of " + phone.serial }),
      el("div", {}, el("code", {}, phone.serial)),
      el("div", { class: "muted" }, phone.model + " · " + phone.screen.width + "×" + phone.screen.height)));
  }
  const select = document.getElementById("device");
  const chosen = select.value;
  select.replaceChildren(...phones.map((p) => el("option", { value: p.serial }, p.serial)));
  if (phones.some((p) => p.serial === chosen)) select.value = chosen;
}

// ---- a task ------------------------------------------------------------------------

let source = null;

function checked(id) {
  return document.getElementById(id).checked;
}

async function startTask(event) {
  event.preventDefault();
  showError("form-error", null);
  const form = {
    instruction: document.getElementById("instruction").value,
    device: document.getElementById("device").value,
    theta: document.getElementById("theta").value,
    max_steps: document.getElementById("max-steps").value,
    action_reflector: checked("action-reflector"),
    trajectory_reflector: checked("trajectory-reflector"),
    global_reflector: checked("global-reflector"),
    progressor: checked("progressor"),
    knowledge: checked("knowledge"),
  };
  const button = document.getElementById("start");
  button.disabled = true;
  try {
    const task = await api("/api/tasks", {
      method: "POST",
      headers: { "content-type": "application/json" },
      body: JSON.stringify(form),
    });
    follow(task);
  } catch (error) {
    showError("form-error", error);
  } finally {
    button.disabled = false;
  }
}

function setStatus(text) {
  const status = document.getElementById("task-status");
  status.textContent = text;
  status.className = "status " + text;
}

/** Shows a task and follows its events until its result. */
function follow(task) {
  if (source) source.close();
  document.getElementById("task-section").hidden = false;
  document.getElementById("task-id").textContent = task.task_id;
  document.getElementById("task-instruction").textContent = task.instruction;
  document.getElementById("task-device").textContent = task.device;
  document.getElementById("steps").replaceChildren();
  document.getElementById("task-result").hidden = true;
  document.getElementById("task-report").hidden = true;
  const cancel = document.getElementById("cancel");
  cancel.hidden = false;
  cancel.disabled = false;
  cancel.onclick = () => cancelTask(task);
  setStatus("running");

  source = new EventSource(withToken("/api/tasks/" + encodeURIComponent(task.task_id) + "/events"));
  source.addEventListener("step", (e) => addStep(task, JSON.parse(e.data)));
  source.addEventListener("reflection", (e) => addReflection(JSON.parse(e.data)));
  source.addEventListener("progress", (e) => addProgress(JSON.parse(e.data)));
  source.addEventListener("event", (e) => onEvent(JSON.parse(e.data)));
  source.addEventListener("outcome", (e) => addOutcome(JSON.parse(e.data)));
  source.addEventListener("call", (e) => addCall(JSON.parse(e.data)));
  source.addEventListener("result", (e) => {
    finished(task, JSON.parse(e.data));
    source.close();
  });
  source.addEventListener("error", (e) => {
    if (e.data) {
      setStatus("error");
      showResult(JSON.parse(e.data).message);
      source.close();
    }
  });
}

function stepCard(n) {
  let card = document.querySelector('.step[data-step="' + n + '"]');
  if (!card) {
    card = el("li", { class: "step", "data-step": n },
      el("div", { class: "shot" }),
      el("div", { class: "text" }, el("div", { class: "head" }), el("div", { class: "checks" })));
    document.getElementById("steps").append(card);
  }
  return card;
}

function addStep(task, step) {
  const card = stepCard(step.step);
  const confidence = step.confidence === null ? "n/a" : step.confidence.toFixed(4);
  const failed = step.execution.status === "failed" ? " — FAILED: " + step.execution.error : "";
  card.querySelector(".head").replaceChildren(
    el("b", {}, "step " + step.step + " "), el("code", { class: "action" }, step.action_text),
    el("div", { class: "description" }, step.description + failed),
    el("div", { class: "thought" }, step.thought),
    el("div", { class: "muted" }, "confidence " + confidence));
  const frame = step.frame_after || step.frame_before;
  if (frame) {
    const src = withToken("/api/devices/" + encodeURIComponent(task.device) + "/frames/" +
      encodeURIComponent(frame));
    card.querySelector(".shot").replaceChildren(el("img", { src, alt: "after step " + step.step }));
  }
}

function addReflection(record) {
  const card = stepCard(record.step);
  card.querySelector(".checks").append(
    el("div", { class: "reflection", "data-level": record.level }, record.level + " reflection: " + record.text));
}

function addProgress(record) {
  if (!record.progress) return;
  stepCard(record.step).querySelector(".checks").append(
    el("div", { class: "progress" }, "progress: " + record.progress));
}

function addOutcome(outcome) {
  const t = outcome.timings;
  stepCard(outcome.step).querySelector(".checks").append(
    el("div", { class: "timings muted" },
      "model " + t.model_ms + " ms · act " + t.act_ms + " ms (execute " + t.execute_ms +
      " ms, settle " + t.settle_ms + " ms)"));
}

function addCall(call) {
  stepCard(call.step).querySelector(".checks").append(
    el("div", { class: "call muted", "data-role": call.role },
      "model call " + call.seq + ": " + call.role + " " + call.model + " (" + call.prompt_tokens +
      " + " + call.completion_tokens + " tokens, " + call.latency_ms + " ms)"));
}

function onEvent(event) {
  if (event.event === "resumed") setStatus("running (resumed from step " + event.from_step + ")");
}

function showResult(text) {
  const node = document.getElementById("task-result");
  node.textContent = text;
  node.hidden = false;
  document.getElementById("cancel").hidden = true;
}

function finished(task, result) {
  setStatus(result.outcome);
  showResult(result.outcome + " after " + result.steps + " steps — " + result.reason +
    (result.answer ? " — answer: " + result.answer : ""));
  const report = document.getElementById("task-report");
  report.href = withToken("/runs/" + encodeURIComponent(task.task_id) + "/report");
  report.hidden = false;
  // The recorder writes the record's last lines a moment after the result.
  setTimeout(loadRuns, 1000);
}

async function cancelTask(task) {
  const button = document.getElementById("cancel");
  button.disabled = true;
  try {
    const reply = await api("/api/tasks/" + encodeURIComponent(task.task_id) + "/cancel", { method: "POST" });
    if (!reply.cancelling) showResult("the task was no longer running");
    else setStatus("cancelling");
  } catch (error) {
    button.disabled = false;
    showResult("cannot cancel: " + error.message);
  }
}

// ---- history -----------------------------------------------------------------------

async function loadRuns() {
  const body = document.querySelector("#runs tbody");
  let runs;
  try {
    runs = await api("/api/runs");
  } catch (error) {
    body.replaceChildren(el("tr", {}, el("td", { colspan: 5, class: "error" }, error.message)));
    return;
  }
  body.replaceChildren(...runs.map((run) => el("tr", { "data-task": run.task_id },
    el("td", {}, el("code", {}, run.task_id)),
    el("td", { class: "outcome" }, run.outcome, run.finished ? null : followRunButton(run.task_id), run.finished ? null : cancelRunButton(run.task_id)),
    el("td", {}, run.steps),
    el("td", {}, run.instruction || ""),
    el("td", {}, el("a", { class: "report-link", href: withToken("/runs/" + encodeURIComponent(run.task_id) + "/report") }, "report")))));
}

/** A running task in the history, wherever it was started: a button that shows it live. */
function followRunButton(taskId) {
  const button = el("button", { type: "button", class: "follow-run" }, "follow");
  button.onclick = async () => {
    button.disabled = true;
    try {
      follow(await api("/api/tasks/" + encodeURIComponent(taskId) + "/follow", { method: "POST" }));
      document.getElementById("task-section").scrollIntoView();
    } catch (error) {
      button.title = "cannot follow: " + error.message;
    } finally {
      button.disabled = false;
    }
  };
  return button;
}

/** A running task in the history, wherever it was started: a button that stops it. */
function cancelRunButton(taskId) {
  const button = el("button", { type: "button", class: "cancel-run" }, "cancel");
  button.onclick = async () => {
    button.disabled = true;
    try {
      const reply = await api("/api/tasks/" + encodeURIComponent(taskId) + "/cancel", { method: "POST" });
      button.replaceWith(reply.cancelling ? " (cancelling)" : " (no longer running)");
      setTimeout(loadRuns, 2000);
    } catch (error) {
      button.disabled = false;
      button.title = "cannot cancel: " + error.message;
    }
  };
  return button;
}

// ---- knowledge ---------------------------------------------------------------------

async function searchKnowledge(event) {
  event.preventDefault();
  const q = document.getElementById("knowledge-q").value;
  const app = document.getElementById("knowledge-app").value;
  const list = document.getElementById("knowledge-results");
  showError("knowledge-error", null);
  try {
    const items = await api("/api/knowledge?q=" + encodeURIComponent(q) + "&app=" + encodeURIComponent(app));
    list.replaceChildren(...items.map((s) => el("li", {},
      el("b", {}, "[" + s.item.app + "] "), s.item.text, el("span", { class: "muted" }, " (" + s.score.toFixed(3) + ")"))));
    if (items.length === 0) list.replaceChildren(el("li", { class: "muted" }, "no knowledge matches"));
  } catch (error) {
    showError("knowledge-error", error);
  }
}

// ---- start -------------------------------------------------------------------------

document.getElementById("task-form").addEventListener("submit", startTask);
document.getElementById("knowledge-form").addEventListener("submit", searchKnowledge);
document.getElementById("refresh-runs").addEventListener("click", loadRuns);
/** After a reload, follow the newest task this console started, if it still runs. */
async function resumeFollowing() {
  try {
    const tasks = await api("/api/tasks");
    if (tasks.length > 0 && tasks[0].state === "running") follow(tasks[0]);
  } catch (error) {
    // The form still works; the task shows in the history when it ends.
  }
}

loadPhones();
loadRuns();
resumeFollowing();
setInterval(loadPhones, 5000);
