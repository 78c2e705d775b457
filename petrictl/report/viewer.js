/* petrictl run viewer. Reads the JSON in #petrictl-run (events, one step per event, the
 * nets and trees as SVG, the video's src); with "live" it receives the events as
 * server-sent events instead. No external resources. window.petrictl is the page's API
 * (tests use it): select(i), selected(), count(). */
(function () {
  "use strict";
  const D = JSON.parse(document.getElementById("petrictl-run").textContent);
  const S = { sel: -1, shownNet: -1, level: "", done: false, received: [] };
  const LEVELS = D.levels || {};  // a hierarchical net's run: each sub-task's own net
  const DOTS = { 1: [[0, 0]], 2: [[-0.4, 0], [0.4, 0]], 3: [[-0.4, -0.3], [0.4, -0.3], [0, 0.4]],
    4: [[-0.4, -0.4], [0.4, -0.4], [-0.4, 0.4], [0.4, 0.4]],
    5: [[-0.45, -0.45], [0.45, -0.45], [-0.45, 0.45], [0.45, 0.45], [0, 0]] };
  const SVGNS = "http://www.w3.org/2000/svg";

  function el(tag, attrs, ...kids) {
    const node = document.createElement(tag);
    for (const [k, v] of Object.entries(attrs || {})) {
      if (k === "text") node.textContent = v; else node.setAttribute(k, v);
    }
    for (const kid of kids) node.append(kid);
    return node;
  }
  const $ = (id) => document.getElementById(id);

  function markingText(m) {
    if (m === null || m === undefined) return "unknown";
    const parts = placeOrder().filter((p) => m[p]).map((p) => (m[p] === 1 ? p : p + "=" + m[p]));
    for (const p of Object.keys(m).sort()) if (m[p] && !placeOrder().includes(p)) parts.push(p);
    return parts.join(",") || "{}";
  }
  function placeOrder() {
    return Array.from(document.querySelectorAll("#net g.place")).map((g) => g.id.slice(6));
  }

  function summary(e) {
    switch (e.event) {
      case "start": return "net " + e.net + ", seed " + e.seed;
      case "perturbation": return e.description;
      case "observation": {
        const again = e.again ? "looked again" + (e.camera ? " from the " + e.camera : "") + " for " + e.again.join(", ") + ": " : "";
        const top = e.belief && e.belief.markings.length ? " belief " + e.belief.markings[0].p.toFixed(2) : (e.belief ? " belief: no marking" : "");
        if (e.marking === null) return again + "#" + e.step + " unknown: " + Object.keys(e.unknown || {}).join(", ") + top;
        return again + "#" + e.step + " " + (e.marking_name ? e.marking_name + " " : "") + "(" + markingText(e.marking) + ")" + top;
      }
      case "plan": return "(" + e.reason + ") " + planText(e);
      case "error":
        return levelTag(e) + (e.kind === "known"
          ? "after " + (e.after || "the start") + ": " + e.observed + ", expected " + e.expected
          : (e.description || e.observed));
      case "ask": return e.question + " → " + e.answer;
      case "teach": return "the person demonstrates " + (typeof e.script === "string" ? e.script : "a correction");
      case "learned": return (e.sound ? "passes the check: " : "refused: ") + "+" +
        e.added_places.length + " places, +" + e.added_transitions.length + " transitions";
      case "action": return levelTag(e) + e.index + ": " + e.transition + (e.ok ? " ok" : " failed: " + e.reason);
      case "verdict": return e.verdict + " — " + e.reason;
      default: return "";
    }
  }

  function levelTag(e) {  // "[tower] " for a step inside a sub-task, "[top] " at the top
    if (typeof e.level !== "string") return "";
    return "[" + (e.level || "top") + "] ";
  }
  function planText(e) {  // the plan by level: "in tower: tower.t3, then at the top: pyramid"
    if (!e.segments) return e.path.join(" ") || "nothing to do";
    const parts = e.segments.map((s) => (s.level ? "in " + s.level : "at the top") + ": " + s.path.join(" "));
    return (e.tried ? "(no plan inside " + e.tried.join(", ") + ") " : "") + parts.join(", then ");
  }

  function renderLevels() {  // the sub-task bar: the whole task, or one sub-task opened
    const bar = $("levels");
    bar.textContent = "";
    const names = Object.keys(LEVELS);
    if (!names.length) return;
    const cur = D.events[S.sel] || {};
    for (const name of ["", ...names]) {
      const b = el("button", { type: "button", "data-level": name, text: name ? "sub-task " + name : "whole task" });
      if (name === S.level) b.classList.add("open");
      if (name && typeof cur.level === "string" && (cur.level === name || cur.level.startsWith(name + "."))) b.classList.add("here");
      b.addEventListener("click", () => openLevel(name));
      bar.append(b);
    }
  }
  function openLevel(name) {
    S.level = name && LEVELS[name] !== undefined ? name : "";
    S.shownNet = -1;
    select(S.sel < 0 ? 0 : S.sel);
  }

  function layout() {
    const app = $("app");
    app.textContent = "";
    app.append(
      el("header", {}, el("h1", { text: "petrictl run " + (D.facts.log || "") }),
        el("div", { id: "facts", class: "facts" }),
        el("div", { id: "live-status" })),
      el("main", {},
        el("section", { id: "timeline" }, el("h2", { text: "Timeline" }),
          el("div", { class: "hint", text: "click an event, or step with ← → (Home, End)" }),
          el("ol", { id: "events" })),
        el("section", { id: "center" }, el("h2", { id: "net-title", text: "Net" }),
          el("div", { id: "levels", class: "levels" }),
          el("div", { id: "marking" }), el("div", { id: "net" }),
          el("div", { class: "legend" }, ...["action", "outcome", "recovery", "disturbance"].map(
            (k) => el("span", { class: "l-" + k, text: k })),
          el("span", { class: "l-fired", text: "fired" }),
          el("span", { class: "l-added", text: "added by the lesson" }),
          el("span", { class: "l-twin", text: "its twin (generalised, not taught)" })),
          el("h2", { text: "Plan and reachability tree" }), el("div", { id: "plan" }),
          el("div", { id: "tree" })),
        el("section", { id: "side" },
          D.video ? el("video", { id: "video", controls: "", preload: "auto", src: D.video, muted: "" }) : "",
          el("h2", { text: "Lesson" }), el("div", { id: "lesson", class: "muted", text: "no lesson yet" }),
          el("h2", { text: "Event" }), el("div", { id: "detail" }))));
  }

  function renderFacts() {
    const start = D.events.find((e) => e.event === "start") || {};
    const end = D.events.find((e) => e.event === "verdict");
    const o = start.options || {};
    const v = start.versions || {};
    const facts = $("facts");
    facts.textContent = "";
    const add = (k, val) => { if (val !== undefined && val !== null && val !== "") facts.append(el("span", {}, k + " ", el("b", { text: String(val) }))); };
    add("net", start.net); add("case", o.case); add("net file", o.net_file); add("scene", o.scene);
    add("seed", start.seed); add("goal", start.goal ? markingText(start.goal) : null);
    add("petrictl", v.petrictl); add("python", v.python); add("pybullet", v.pybullet);
    add("events", D.events.length);
    const badge = el("span", { id: "verdict", class: "verdict " + (end ? (end.reached_goal ? "ok" : "bad") : "pending"),
      text: end ? end.verdict + " — " + end.reason + " (" + end.actions.length + " actions, " + end.seconds + " s)" : (D.live ? "running…" : "no verdict") });
    facts.append(badge);
  }

  function addItem(i) {
    const e = D.events[i];
    const li = el("li", { class: "ev-" + e.event, "data-seq": String(e.seq), "data-i": String(i) },
      el("span", { class: "k", text: e.event }), el("span", { text: summary(e) }));
    li.addEventListener("click", () => select(i));
    $("events").append(li);
  }

  function showNet(k) {
    const key = k + "|" + S.level;
    if (S.shownNet === key || D.nets[k] === undefined) return;
    const sub = S.level ? LEVELS[S.level] : undefined;
    $("net").innerHTML = sub !== undefined ? sub : D.nets[k];
    $("net").dataset.net = String(k);
    $("net").dataset.level = sub !== undefined ? S.level : "";
    $("net-title").textContent = (k === 0 ? "Net" : "Net after lesson " + k) +
      (sub !== undefined ? ": sub-task " + S.level + " (its part of the flattened net)" : "");
    S.shownNet = key;
    const svg = $("net").querySelector("svg");
    const layer = document.createElementNS(SVGNS, "g");
    layer.setAttribute("id", "tokens");
    svg.append(layer);
    S.places = Array.from(svg.querySelectorAll("g.place")).map((g) => {
      const b = g.querySelector("path").getBBox();
      return { g: g, pid: g.id.slice(6), cx: b.x + b.width / 2, cy: b.y + b.height / 2, r: b.width / 2 };
    });
  }

  function drawTokens(m) {
    const layer = $("tokens");
    if (!layer) return;
    layer.textContent = "";
    for (const { g, pid, cx, cy, r } of S.places) {
      const k = m ? (m[pid] || 0) : 0;
      g.dataset.tokens = m ? String(k) : "";
      if (k > 0 && k <= 5) {
        for (const [ox, oy] of DOTS[k]) {
          const c = document.createElementNS(SVGNS, "circle");
          c.setAttribute("class", "token"); c.setAttribute("data-place", pid);
          c.setAttribute("cx", cx + ox * r * 0.55); c.setAttribute("cy", cy - oy * r * 0.55);
          c.setAttribute("r", r * 0.16);
          layer.append(c);
        }
      } else if (k > 5) {
        const t = document.createElementNS(SVGNS, "text");
        t.setAttribute("class", "token-count"); t.setAttribute("x", cx); t.setAttribute("y", cy);
        t.textContent = String(k);
        layer.append(t);
      }
    }
  }

  function highlight(step) {
    for (const g of document.querySelectorAll("#net .fired, #net .added, #net .twin")) g.classList.remove("fired", "added", "twin");
    if (step.fired) { const g = $("transition-" + step.fired); if (g) g.classList.add("fired"); }
    if (step.lesson) {
      for (const p of step.lesson.places) { const g = $("place-" + p); if (g) g.classList.add("added"); }
      for (const t of step.lesson.transitions) { const g = $("transition-" + t); if (g) g.classList.add("added"); }
      for (const n of step.lesson.twins || []) { const g = $("place-" + n) || $("transition-" + n); if (g) g.classList.add("twin"); }
    }
  }

  function renderMarking(step) {
    const box = $("marking");
    box.className = step.marking === null ? "unknown" : "";
    box.dataset.marking = step.marking === null ? "unknown" : markingText(step.marking);
    box.textContent = step.marking === null
      ? "unknown state: " + (step.unknown.join(", ") || "?") + " in no known state"
      : (step.seen === "observed" ? "observed marking " : "expected (initial) marking ") + markingText(step.marking);
  }

  function stateText(st) {
    if (!st || typeof st !== "object") return "in no clear state";
    let text = st.object + (st.at === "table" ? " outside every region" : " at " + st.at);
    if (st.on && st.on.length) text += " on " + st.on.join(" and ");
    if (st.under && st.under.length) text += " under " + st.under.join(" and ");
    for (const [k, v] of Object.entries(st)) {
      if (!["object", "at", "on", "under"].includes(k) && v !== null && v !== undefined) text += " " + k + "=" + v;
    }
    return text;
  }
  const isMarking = (v) => Object.values(v).every((n) => typeof n === "number");
  const isStates = (v) => Object.values(v).every((s) => s === null || (typeof s === "object" && "object" in s));

  function valueNode(v) {  // a value of an event, in words (lists inline, states one a line)
    if (v === null || v === undefined) return document.createTextNode("—");
    if (typeof v === "boolean") return document.createTextNode(v ? "yes" : "no");
    if (Array.isArray(v)) return document.createTextNode(v.map((x) => valueNode(x).textContent).join(", ") || "none");
    if (typeof v !== "object") return document.createTextNode(String(v));
    const keys = Object.keys(v);
    if (!keys.length) return document.createTextNode("none");
    if ("object" in v && "at" in v) return document.createTextNode(stateText(v));
    if (isMarking(v)) return document.createTextNode(markingText(v));
    if (isStates(v)) return el("ul", { class: "states" }, ...keys.map((o) => el("li", { text: v[o] === null ? o + " in no clear state" : stateText(v[o]) })));
    return el("ul", { class: "kv" }, ...keys.map((k) => el("li", {}, el("span", { class: "muted", text: k.replace(/_/g, " ") + " " }), valueNode(v[k]))));
  }

  function beliefNode(b) {  // the look's belief: its likeliest markings, and each object
    const marks = b.markings.map((m) => el("li", { text: markingText(m.marking) + ": " + m.p.toFixed(3) }));
    const objs = Object.entries(b.objects).map(([o, x]) => el("li", {
      text: o + ": " + (x.place || "no place") + " " + x.p.toFixed(3) + " (other " + x.other.toFixed(3) + ", unseen " + x.unseen.toFixed(3) + ")" }));
    return el("div", { class: "belief" },
      el("ul", { class: "kv" }, ...(marks.length ? marks : [el("li", { text: "no marking believed" })])),
      el("ul", { class: "states" }, ...objs));
  }

  function renderDetail(e) {
    const rows = Object.entries(e).filter(([k]) => !["v", "event", "versions"].includes(k));
    const table = el("table", { class: "rows" });
    for (const [k, v] of rows) table.append(el("tr", { "data-key": k }, el("th", { text: k.replace(/_/g, " ") }),
      el("td", {}, k === "belief" && v ? beliefNode(v) : valueNode(v))));
    const raw = el("details", { class: "raw" }, el("summary", { text: "raw JSON" }),
      el("pre", { text: JSON.stringify(e, null, 1) }));
    $("detail").textContent = "";
    $("detail").append(el("div", { class: "what" }, el("b", { text: e.event + " " }), summary(e)), table, raw);
  }

  function lastBefore(i, test) {
    for (let j = i; j >= 0; j--) if (test(D.steps[j], D.events[j])) return j;
    return -1;
  }

  function renderPlan(i) {
    const j = lastBefore(i, (s) => s.tree !== null);
    const plan = $("plan"), tree = $("tree");
    if (j < 0) {
      plan.textContent = later((e) => e.event === "plan", "plan"); plan.className = "muted";
      tree.textContent = ""; tree.dataset.tree = ""; S.treeShown = undefined; return;
    }
    const e = D.events[j], k = D.steps[j].tree;
    plan.className = j === i ? "" : "muted";
    plan.textContent = "";
    plan.dataset.plan = e.path.join(" ");
    plan.append("plan " + (k + 1) + " (" + e.reason + ") from " + markingText(e.from) + ": ",
      el("code", { text: planText(e) }), " — " + e.explored + " markings explored" +
      (j === i ? "" : " (made at event " + e.seq + ")"));
    const svg = D.tree_of ? D.trees[D.tree_of[k]] : D.trees[k];
    if (S.treeShown !== svg || S.treeShown === undefined) {  // redraw only another tree
      tree.innerHTML = svg !== undefined ? svg : "<p class='muted'>drawing the tree…</p>";
      S.treeShown = svg;
    }
    tree.dataset.tree = String(k);
    tree.dataset.ready = String(svg !== undefined);
  }

  function later(test, what) {  // "no plan yet (the first comes at event 7)"
    const k = D.events.findIndex(test);
    return k < 0 ? "no " + what + " in this run" : "no " + what + " yet (the first comes at event " + D.events[k].seq + ")";
  }

  function twinText(e) {  // a generalised lesson's pose twins, beyond what it was taught
    const g = e.generalised || {};
    if (!Object.keys(g).length) return "";
    const copies = e.twin_transitions || {};
    return Object.entries(g).map(([p, t]) => t + ", the pose twin of " + p).join("; ") + " (turned ↔ not turned)" +
      (Object.keys(copies).length ? "; " + Object.keys(copies).join(", ") + " copy " + Object.values(copies).join(", ") : "");
  }

  function renderLesson(i) {
    const j = lastBefore(i, (s) => s.lesson !== null);
    const box = $("lesson");
    if (j < 0) { box.className = "muted"; box.textContent = later((e) => e.event === "learned", "lesson"); box.dataset.lesson = ""; return; }
    const e = D.events[j];
    box.className = e.sound ? "sound" : "refused";
    box.dataset.lesson = String(e.seq);
    box.textContent = (j === i ? "" : "(event " + e.seq + ") ") + "after " + (e.failed || "the start") +
      ": added places " + (e.added_places.join(", ") || "-") + "; transitions " +
      (e.added_transitions.join(", ") || "-") + (e.recovery ? "; recovery " + e.recovery : "") +
      ". Recovery check: " + (e.sound ? "passes" : "refused — " + e.violations.join("; "));
    const twin = twinText(e);
    if (twin) box.append(el("div", { class: "twin", id: "lesson-twin" }, el("b", { text: "Generalised, not taught: " }), twin));
  }

  function select(i, fromVideo) {
    if (i < 0 || i >= D.events.length) return;
    S.sel = i;
    const step = D.steps[i], e = D.events[i];
    for (const li of document.querySelectorAll("#events li.selected")) li.classList.remove("selected");
    const li = document.querySelector('#events li[data-i="' + i + '"]');
    if (li) { li.classList.add("selected"); li.scrollIntoView({ block: "nearest" }); }
    showNet(step.net);
    renderLevels();
    drawTokens(step.marking);
    highlight(step);
    renderMarking(step);
    renderDetail(e);
    renderPlan(i);
    renderLesson(i);
    document.body.dataset.selected = String(i);
    const video = $("video");
    if (video && !fromVideo && typeof e.video_t === "number") video.currentTime = e.video_t;
  }

  function followVideo() {
    const video = $("video");
    const t = video.currentTime + 1e-3;
    let k = -1;
    for (let i = 0; i < D.events.length; i++) if (typeof D.events[i].video_t === "number" && D.events[i].video_t <= t) k = i;
    if (k < 0) return;
    const cur = D.events[S.sel];
    if (cur && cur.video_t === D.events[k].video_t) return;  // the selection is at that moment
    select(k, true);
  }

  function telling() {  // where a reader starts: the first error, else the verdict
    const first = D.events.findIndex((e) => e.event === "error");
    if (first >= 0) return first;
    const end = D.events.findIndex((e) => e.event === "verdict");
    return end >= 0 ? end : 0;
  }

  function onKey(ev) {
    if (ev.target && ev.target.tagName === "VIDEO") return;
    const last = D.events.length - 1;
    const to = { ArrowRight: S.sel + 1, ArrowDown: S.sel + 1, ArrowLeft: S.sel - 1, ArrowUp: S.sel - 1, Home: 0, End: last }[ev.key];
    if (to === undefined) return;
    ev.preventDefault();
    select(Math.max(0, Math.min(last, to)));
  }

  function live() {
    const status = $("live-status");
    status.textContent = "live: connecting…";
    const source = new EventSource("events");
    source.onmessage = (m) => {
      const msg = JSON.parse(m.data);
      if (msg.type === "event") {
        if (msg.seq !== D.events.length) return;  // a repeat after a reconnection
        const follow = S.sel === D.events.length - 1;
        D.events.push(msg.event); D.steps.push(msg.step);
        addItem(msg.seq);
        if (follow) select(msg.seq);
        renderFacts();
        S.received.push([msg.seq, Date.now()]);  // when the page showed it (benchmarks)
        status.textContent = "live: " + D.events.length + " events";
      } else if (msg.type === "net") {
        D.nets[msg.index] = msg.svg;
        if (S.sel >= 0 && D.steps[S.sel].net === msg.index) { S.shownNet = -1; select(S.sel); }
      } else if (msg.type === "level") {  // a sub-task the run entered: its own net
        LEVELS[msg.index] = msg.svg;
        renderLevels();
      } else if (msg.type === "tree") {
        D.trees[msg.index] = msg.svg;
        if (S.sel >= 0) renderPlan(S.sel);
      } else if (msg.type === "end") {
        S.done = true;
        source.close();
        status.textContent = "live: the run has ended (" + D.events.length + " events)";
        document.body.dataset.live = "ended";
      }
    };
    source.onopen = () => { status.textContent = "live: connected, " + D.events.length + " events"; };
    source.onerror = () => { if (!S.done) status.textContent = "live: connection lost, retrying…"; };
  }

  layout();
  D.events.forEach((_, i) => addItem(i));
  renderFacts();
  document.addEventListener("keydown", onKey);
  const video = $("video");
  if (video) { video.addEventListener("timeupdate", followVideo); video.addEventListener("seeked", followVideo); }
  if (D.events.length) select(D.live ? D.events.length - 1 : telling());
  if (D.live) live();
  window.petrictl = { select: (i) => select(i), selected: () => S.sel, count: () => D.events.length, data: D,
    received: () => S.received, openLevel: (name) => openLevel(name), level: () => S.level };
})();
