// Browser tests of the wasm build: the site in web/dist (scripts/build-web.sh), served on
// 127.0.0.1 by python3's http.server, in Debian's chromium, headless, driven by playwright-core
// over the DevTools protocol. WebGL2 through SwiftShader (no GPU needed); the WebGPU start is
// checked separately (its headless screenshots are blank, so no pixels there).
//
//   scripts/test-web.sh                          (builds, installs, runs this)
//   node --test --test-reporter=spec tests/web/browser.test.mjs   (site already built)
//
// Environment: WEB_DIST (default web/dist), CHROMIUM (default /usr/bin/chromium).
// Screenshots of each step go to tests/web/artifacts/ (ignored by git).

import { after, before, test } from "node:test";
import assert from "node:assert/strict";
import { spawn } from "node:child_process";
import { existsSync, mkdirSync, readFileSync, writeFileSync } from "node:fs";
import path from "node:path";
import { fileURLToPath } from "node:url";
import { chromium } from "playwright-core";
import { PNG } from "pngjs";

const HERE = path.dirname(fileURLToPath(import.meta.url));
const ROOT = path.resolve(HERE, "../..");
const DIST = path.resolve(process.env.WEB_DIST ?? path.join(ROOT, "web/dist"));
const CHROMIUM = process.env.CHROMIUM ?? "/usr/bin/chromium";
const ARTIFACTS = path.join(HERE, "artifacts");
/// The first frame computes the design search in wasm and SwiftShader compiles the shaders.
const READY_TIMEOUT_MS = 120_000;
/// The window sizes people use: the first page (load, screenshot, lambda drag) and the pages
/// compared with its pictures (share links) open at a laptop's 1280x800, every other page at a
/// classroom projector's 1024x768. SwiftShader paints on the CPU and each input event waits for
/// a painted frame, so the smaller window runs the suite about a fifth faster (143 s against
/// 175 s with every page at 1280x800, on the 2-core machine, 2026-12-17).
const WIDE = { width: 1280, height: 800 };
const VIEWPORT = { width: 1024, height: 768 };

// Flags that work offline, as root and without a GPU (see web/README.md).
const BASE_ARGS = [
  "--no-sandbox",
  "--disable-quic",
  "--no-first-run",
  "--disable-background-networking",
  "--disable-component-update",
  "--disable-sync",
  "--disable-default-apps",
  "--disable-extensions",
];
const WEBGL_ARGS = ["--enable-unsafe-swiftshader", "--use-angle=swiftshader", "--ignore-gpu-blocklist"];
const WEBGPU_ARGS = ["--enable-unsafe-webgpu", "--enable-unsafe-swiftshader", "--use-angle=swiftshader"];

/// Table 2 of the paper (assets/table2_family.csv): K of each member.
const TABLE2_K = [2.2858, 2.2669, 2.3935, 2.5229, 2.7573, 2.8144, 2.8499, 2.9354];
const mean = (xs) => xs.reduce((a, b) => a + b, 0) / xs.length;
/// Kc = 1 / (lambda K0), K0 the members' mean (Eqs. 6, 18).
const kcOf = (lambda, ks = TABLE2_K) => 1 / (lambda * mean(ks));
const DEFAULTS = { lambda: 0.265, omega: 5, view: "overview" };

let server;
let baseUrl;
let browser;
const timings = {};

/// Starts `python3 -m http.server` on a free port; resolves with its base URL.
function startServer() {
  return new Promise((resolve, reject) => {
    const proc = spawn("python3", ["-u", "-m", "http.server", "--bind", "127.0.0.1", "0", "--directory", DIST], {
      stdio: ["ignore", "pipe", "pipe"],
    });
    let out = "";
    const onData = (chunk) => {
      out += chunk;
      const m = out.match(/port (\d+)/);
      if (m) resolve({ proc, url: `http://127.0.0.1:${m[1]}/` });
    };
    proc.stdout.on("data", onData);
    proc.stderr.on("data", () => {}); // request log
    proc.on("exit", (code) => reject(new Error(`http.server exited (${code}): ${out}`)));
    setTimeout(() => reject(new Error(`http.server did not start: ${out}`)), 15_000);
  });
}

/// A fresh context (empty local storage) and page; collects console errors and page errors.
async function openPage(b, url, { init, viewport = VIEWPORT } = {}) {
  const context = await b.newContext({ viewport, deviceScaleFactor: 1 });
  if (init) await context.addInitScript(init);
  const page = await context.newPage();
  const errors = [];
  const messages = [];
  page.on("console", (m) => {
    messages.push(`${m.type()}: ${m.text()}`);
    if (m.type() === "error") errors.push(m.text());
  });
  page.on("pageerror", (e) => errors.push(`pageerror: ${e.message}`));
  const t0 = Date.now();
  await page.goto(url, { waitUntil: "load" });
  return { context, page, errors, messages, t0 };
}

/// Waits for data-app-ready (or the error box); returns the navigation-to-ready time, ms.
async function waitReady(p) {
  await p.page.waitForFunction(
    () => document.body.dataset.appReady === "1" || document.body.dataset.appError === "1",
    null,
    { timeout: READY_TIMEOUT_MS, polling: 100 },
  );
  const state = await p.page.evaluate(() => ({
    error: document.body.dataset.appError === "1" ? document.getElementById("error_text").textContent : null,
    readyMs: window.__robustServoReadyMs ?? null,
  }));
  assert.equal(state.error, null, `the app showed its error box: ${state.error}\n${p.messages.join("\n")}`);
  return state.readyMs ?? Date.now() - p.t0;
}

const hooks = (page) => page.evaluate(() => JSON.parse(JSON.stringify(window.__robustServo)));

/// Statistics of the frames after frame `from` (the app's frame log, see src/web.rs): eframe's
/// time of the whole frame (logic, tessellation, painting) and the app's share of it.
async function frameStats(page, from) {
  const log = (await page.evaluate(() => window.__robustServoFrameLog())).filter((r) => r[0] > from);
  const stat = (xs) => {
    const s = [...xs].sort((a, b) => a - b);
    const q = (f) => s[Math.min(s.length - 1, Math.floor(f * s.length))];
    return { median: Math.round(q(0.5) * 10) / 10, p90: Math.round(q(0.9) * 10) / 10, max: Math.round(s[s.length - 1] * 10) / 10 };
  };
  return {
    frames: log.length,
    frameMs: stat(log.map((r) => r[1])),
    appMs: stat(log.map((r) => r[2])),
    recomputeMs: stat(log.map((r) => r[3]).filter((x) => x > 0)),
    over16ms: log.filter((r) => r[1] > 16).length,
  };
}

function assertNoErrors(p) {
  const panics = p.messages.filter((m) => /panick/i.test(m));
  assert.deepEqual(panics, [], "a panic was logged");
  assert.deepEqual(p.errors, [], `console errors:\n${p.errors.join("\n")}`);
}

/// The canvas as an RGBA image, once two screenshots in a row agree (the frame has settled).
async function canvasImage(page, name) {
  const canvas = page.locator("#the_canvas_id");
  let last = null;
  for (let i = 0; i < 10; i++) {
    const buf = await canvas.screenshot();
    if (last && buf.equals(last)) break;
    last = buf;
    await page.waitForTimeout(250);
  }
  if (name) {
    mkdirSync(ARTIFACTS, { recursive: true });
    writeFileSync(path.join(ARTIFACTS, `${name}.png`), last);
  }
  return PNG.sync.read(last);
}

/// Distinct colours and the share of the most common one.
function colourStats(img) {
  const counts = new Map();
  for (let i = 0; i < img.data.length; i += 4) {
    const key = img.data.readUInt32BE(i);
    counts.set(key, (counts.get(key) ?? 0) + 1);
  }
  const n = img.width * img.height;
  return { distinct: counts.size, topShare: Math.max(...counts.values()) / n };
}

/// How many pixels differ (any channel by more than 8) inside [x0, x1) x [y0, y1).
function changedPixels(a, b, [x0, y0, x1, y1] = [0, 0, a.width, a.height]) {
  assert.equal(a.width, b.width);
  assert.equal(a.height, b.height);
  let changed = 0;
  for (let y = Math.max(0, y0); y < Math.min(a.height, y1); y++) {
    for (let x = Math.max(0, x0); x < Math.min(a.width, x1); x++) {
      const i = (y * a.width + x) * 4;
      for (let c = 0; c < 3; c++) {
        if (Math.abs(a.data[i + c] - b.data[i + c]) > 8) {
          changed++;
          break;
        }
      }
    }
  }
  return changed;
}

const close = (a, b, rel = 1e-9) => Math.abs(a - b) <= rel * Math.max(Math.abs(a), Math.abs(b));

/// Unpadded base64url, as src/app/share.rs writes it.
const base64url = (text) => Buffer.from(text, "utf8").toString("base64url");

before(async () => {
  assert.ok(existsSync(path.join(DIST, "index.html")), `${DIST} is not built: run scripts/build-web.sh`);
  assert.ok(existsSync(CHROMIUM), `no chromium at ${CHROMIUM}`);
  ({ proc: server, url: baseUrl } = await startServer());
  browser = await chromium.launch({ executablePath: CHROMIUM, headless: true, args: [...BASE_ARGS, ...WEBGL_ARGS] });
});

after(async () => {
  await browser?.close();
  server?.kill();
  console.log(`timings (ms; not asserted: SwiftShader paints on the CPU): ${JSON.stringify(timings)}`);
});

// Shared by the steps below: the first page, its state and its pictures.
let first;
let firstImage;

test("the page loads, the app starts on WebGL2 and signals ready, without console errors", async () => {
  first = await openPage(browser, `${baseUrl}?renderer=webgl&telemetry`, { viewport: WIDE });
  timings.loadToReadyMs = Math.round(await waitReady(first));
  const h = await hooks(first.page);
  assert.equal(h.ready, true);
  assert.equal(h.backend, "WebGL2");
  assert.equal(h.lambda, DEFAULTS.lambda);
  assert.equal(h.omega, DEFAULTS.omega);
  assert.equal(h.view, DEFAULTS.view);
  assert.ok(close(h.kc, kcOf(h.lambda)), `Kc = ${h.kc}, expected ${kcOf(h.lambda)}`);
  assert.equal(await first.page.locator("#loading").isHidden(), true, "the loading indicator is still shown");
  assert.equal(await first.page.locator("#notice").isHidden(), true, "a notice is shown without a link");
  // The URL carries the state (written at most every 300 ms).
  await first.page.waitForFunction(() => location.hash.length > 1, null, { timeout: 5_000 });
  assert.equal(await first.page.evaluate(() => location.hash), "#lambda=0.265&w=5&view=overview");
  assertNoErrors(first);
});

test("a screenshot of the canvas is neither blank nor uniform", async () => {
  firstImage = await canvasImage(first.page, "01-default");
  assert.equal(firstImage.width, WIDE.width);
  assert.equal(firstImage.height, WIDE.height);
  const stats = colourStats(firstImage);
  assert.ok(stats.distinct > 200, `only ${stats.distinct} colours`);
  assert.ok(stats.topShare < 0.9, `${(stats.topShare * 100).toFixed(1)} % of the pixels have one colour`);
  // Not only the panels: the views (right of the design panel) are drawn too.
  let nonBackground = 0;
  const bg = firstImage.data.readUInt32BE(((firstImage.height - 2) * firstImage.width + firstImage.width - 2) * 4);
  for (let y = 60; y < firstImage.height - 20; y += 2) {
    for (let x = 400; x < firstImage.width - 20; x += 2) {
      if (firstImage.data.readUInt32BE((y * firstImage.width + x) * 4) !== bg) nonBackground++;
    }
  }
  assert.ok(nonBackground > 2_000, `the views are nearly empty (${nonBackground} sampled pixels drawn)`);
  assertNoErrors(first);
});

test("dragging the lambda slider changes the Kc readout and the rendered pixels", async () => {
  const page = first.page;
  const before = await hooks(page);
  const r = before.rects?.lambda_slider;
  assert.ok(r && r.width > 50 && r.height > 5, `no lambda_slider rect in the test hook: ${JSON.stringify(before.rects)}`);
  const box = await page.locator("#the_canvas_id").boundingBox();
  // The rect is the slider's whole response (rail, value box, label); the rail is its left part.
  const y = box.y + r.y + r.height / 2;
  const x0 = box.x + r.x + 0.1 * r.width;
  const x1 = box.x + r.x + 0.45 * r.width;
  await page.mouse.move(x0, y);
  const dragFrom = before.frame;
  await page.mouse.down();
  await page.mouse.move(x1, y, { steps: 12 });
  await page.mouse.up();
  // Move away so that no hover highlight stays on the slider.
  await page.mouse.move(box.x + box.width - 5, box.y + box.height - 5);
  await page.waitForFunction((l) => window.__robustServo.lambda !== l, before.lambda, { timeout: 10_000 });
  const afterImage = await canvasImage(page, "02-after-drag");
  const after = await hooks(page);
  // Reported, not asserted: the CPU time of the app's frames during the drag (the 16 ms
  // budget is for real machines; SwiftShader and a loaded 2-core runner are slower).
  timings.drag = await frameStats(page, dragFrom);
  // For comparison, frames with nothing to recompute (the pointer moving over an empty spot):
  // what the browser's painting costs by itself.
  const idleFrom = (await hooks(page)).frame;
  for (let i = 0; i < 20; i++) {
    await page.mouse.move(box.x + box.width - 5 - (i % 2) * 3, box.y + box.height - 5);
    await page.waitForTimeout(40);
  }
  await page.mouse.move(box.x + box.width - 5, box.y + box.height - 5);
  timings.idle = await frameStats(page, idleFrom);
  assert.ok(after.lambda > before.lambda, `lambda ${before.lambda} -> ${after.lambda}: dragged right, it should grow`);
  assert.ok(after.kc < before.kc, `Kc ${before.kc} -> ${after.kc}: a larger lambda gives a smaller Kc`);
  assert.ok(close(after.kc, kcOf(after.lambda)), `Kc = ${after.kc}, expected 1 / (lambda K0) = ${kcOf(after.lambda)}`);
  // The design panel (readouts) and the views (curves, Nyquist plane) are redrawn.
  const panelRight = Math.round(r.x + r.width) + 40;
  const inPanel = changedPixels(firstImage, afterImage, [0, 0, panelRight, afterImage.height]);
  const inViews = changedPixels(firstImage, afterImage, [panelRight, 0, afterImage.width, afterImage.height]);
  assert.ok(inPanel > 200, `only ${inPanel} pixels changed in the design panel`);
  assert.ok(inViews > 1_000, `only ${inViews} pixels changed in the views`);
  // The URL follows.
  await page.waitForFunction(
    (l) => location.hash.includes(`lambda=${l}&`),
    after.lambda.toString(),
    { timeout: 5_000 },
  );
  first.shared = { ...after, hash: await page.evaluate(() => location.hash), image: afterImage, panelRight };
  assertNoErrors(first);
});

test("a share link restores exactly its state in a fresh browser context", async () => {
  const { hash, lambda, omega, view, kc, image } = first.shared;
  const p = await openPage(browser, `${baseUrl}?renderer=webgl&telemetry${hash}`, { viewport: WIDE });
  await waitReady(p);
  const h = await hooks(p.page);
  assert.equal(h.lambda, lambda);
  assert.equal(h.omega, omega);
  assert.equal(h.view, view);
  assert.equal(h.kc, kc);
  assert.equal(await p.page.locator("#notice").isHidden(), true);
  const img = await canvasImage(p.page, "03-share-link");
  // Same state, same picture: the design panel (slider, readouts) matches the page the link
  // came from; the views may differ a little (egui_plot keeps its auto bounds from earlier
  // frames there), far less than from the default state.
  const panel = [0, 0, first.shared.panelRight, img.height];
  const panelArea = first.shared.panelRight * img.height;
  const panelDiff = changedPixels(image, img, panel);
  assert.ok(panelDiff < 0.005 * panelArea, `${panelDiff} pixels of the design panel differ from the page the link came from`);
  const vsShared = changedPixels(image, img);
  const vsDefault = changedPixels(firstImage, img);
  assert.ok(vsShared < vsDefault / 2, `${vsShared} pixels differ from the link's source page, ${vsDefault} from the default state`);
  assertNoErrors(p);
  await p.context.close();
});

test("the session persists in local storage: the same browser reopens it without a link", async () => {
  const { lambda, kc } = first.shared;
  // Written as the JSON of Save session whenever the session changes (at most every 300 ms).
  await first.page.waitForFunction(
    (l) => {
      try {
        return JSON.parse(localStorage.getItem("robust_servo_session") ?? "null")?.lambda_s === l;
      } catch {
        return false;
      }
    },
    lambda,
    { timeout: 10_000 },
  );
  const page = await first.context.newPage();
  const errors = [];
  page.on("console", (m) => m.type() === "error" && errors.push(m.text()));
  page.on("pageerror", (e) => errors.push(e.message));
  await page.goto(`${baseUrl}?renderer=webgl&telemetry`);
  await page.waitForFunction(() => document.body.dataset.appReady === "1", null, { timeout: READY_TIMEOUT_MS });
  const h = await hooks(page);
  assert.equal(h.lambda, lambda, "lambda was not restored from local storage");
  assert.equal(h.kc, kc);
  assert.deepEqual(errors, []);
  await page.close();
});

test("an unreadable session in local storage gives the defaults and a notice, not a blank page", async () => {
  const p = await openPage(browser, `${baseUrl}?renderer=webgl&telemetry`, {
    init: () => localStorage.setItem("robust_servo_session", '{"lambda_s": "fast"}'),
  });
  await waitReady(p);
  const h = await hooks(p.page);
  assert.equal(h.lambda, DEFAULTS.lambda);
  assert.match(h.notice ?? "", /saved in this browser could not be read.*local storage/s);
  assert.equal(await p.page.locator("#notice").isVisible(), true);
  assertNoErrors(p);
  await p.context.close();
});

/// Clicks the middle of a rectangle of the test hook (CSS pixels relative to the canvas).
async function clickRect(page, r) {
  const box = await page.locator("#the_canvas_id").boundingBox();
  await page.mouse.click(box.x + r.x + r.width / 2, box.y + r.y + r.height / 2);
}

/// Opens the File menu and clicks its item `name` (a rect the app publishes while it shows).
async function clickMenuItem(page, name) {
  await clickRect(page, (await hooks(page)).rects.menu_file);
  await page.waitForFunction((n) => window.__robustServo.rects?.[n]?.width > 0, name, { timeout: 10_000 });
  // egui lays a new popup out once invisibly (its sizing pass) before it takes clicks: wait
  // for two more frames (the pointer moves to keep frames coming).
  const shown = (await hooks(page)).frame;
  const box = await page.locator("#the_canvas_id").boundingBox();
  for (let i = 0; (await hooks(page)).frame < shown + 2; i++) {
    assert.ok(i < 100, "no frames after the menu opened");
    await page.mouse.move(box.x + box.width - 5 - (i % 2), box.y + box.height - 5);
    await page.waitForTimeout(20);
  }
  await clickRect(page, (await hooks(page)).rects[name]);
}

/// Clicks a File menu item that opens the file picker and hands it a file.
async function openWithPicker(page, item, file) {
  const [chooser] = await Promise.all([page.waitForEvent("filechooser", { timeout: 10_000 }), clickMenuItem(page, item)]);
  await chooser.setFiles({ name: file.name, mimeType: file.mimeType ?? "text/plain", buffer: Buffer.from(file.text) });
}

/// Clicks a File menu item that downloads a file; returns its name and bytes.
async function downloadFrom(page, item) {
  const wait = page.waitForEvent("download", { timeout: 20_000 }).catch(async (e) => {
    throw new Error(`${item}: no download (${e.message}); the app says: ${JSON.stringify(await hooks(page).catch(() => null))}`);
  });
  const [download] = await Promise.all([wait, clickMenuItem(page, item)]);
  return { name: download.suggestedFilename(), bytes: readFileSync(await download.path()) };
}

test("files: the picker opens family and session files, a bad one shows where it is wrong and keeps the state", async () => {
  const p = await openPage(browser, `${baseUrl}?renderer=webgl&telemetry`);
  await waitReady(p);
  const page = p.page;
  const start = await hooks(page);
  assert.equal(start.members, TABLE2_K.length);

  // A family of two members through the browser's file picker.
  const family = "label,K,tau,theta\na,2.3,0.1,0.14\nb,2.9,0.36,0.07\n";
  const beforeOpen = (await hooks(page)).frame;
  await openWithPicker(page, "menu_open_family", { name: "two.csv", mimeType: "text/csv", text: family });
  await page.waitForFunction(() => window.__robustServo.members === 2, null, { timeout: 10_000 });
  let h = await hooks(page);
  assert.equal(h.status, "Opened two.csv");
  assert.ok(close(h.kc, kcOf(h.lambda, [2.3, 2.9])), `Kc = ${h.kc}, expected ${kcOf(h.lambda, [2.3, 2.9])}`);
  // Both lambda_min searches of the new family follow over the next frames.
  await page.waitForFunction(() => window.__robustServo.lambdaMinDisk !== null && window.__robustServo.lambdaMinCdt !== null, null, {
    timeout: 20_000,
  });
  h = await hooks(page);
  assert.ok(h.lambdaMinDisk > h.lambdaMinCdt && h.lambdaMinCdt > 0.05, `lambda_min ${h.lambdaMinDisk}, ${h.lambdaMinCdt}`);
  assert.notEqual(h.lambdaMinDisk, start.lambdaMinDisk, "lambda_min did not follow the family");
  timings.familyChange = await frameStats(page, beforeOpen);

  // A malformed one: the error names the file and the line; nothing else changes.
  const bad = "label,K,tau,theta\na,2.5,0.2,0.1\nb,abc,0.2,0.1\n";
  await openWithPicker(page, "menu_open_family", { name: "bad.csv", mimeType: "text/csv", text: bad });
  await page.waitForFunction(() => window.__robustServo.error !== null, null, { timeout: 10_000 });
  const after = await hooks(page);
  assert.match(after.error, /bad\.csv.*line 3/s);
  assert.equal(after.members, 2, "the family was replaced by a malformed file");
  assert.equal(after.kc, h.kc);
  await canvasImage(page, "06-file-error");

  // A session file: lambda, w and view as written.
  const session = { lambda_s: 0.7, omega_rad_s: 3, view: "Curves" };
  await openWithPicker(page, "menu_open_session", { name: "s.json", mimeType: "application/json", text: JSON.stringify(session) });
  await page.waitForFunction(() => window.__robustServo.lambda === 0.7, null, { timeout: 10_000 });
  h = await hooks(page);
  assert.equal(h.omega, 3);
  assert.equal(h.view, "curves");
  assert.equal(h.members, TABLE2_K.length, "a session without a family has the default family");
  assertNoErrors(p);
  await p.context.close();
});

test("files: save session, export curves CSV and the view as PNG are downloads; copy share link", async () => {
  const p = await openPage(browser, `${baseUrl}?renderer=webgl&telemetry#lambda=0.4&w=7&view=overview`);
  await waitReady(p);
  const page = p.page;
  const h = await hooks(page);
  assert.equal(h.lambda, 0.4);

  const session = await downloadFrom(page, "menu_save_session");
  assert.equal(session.name, "session.json");
  const saved = JSON.parse(session.bytes.toString("utf8"));
  assert.equal(saved.lambda_s, 0.4);
  assert.equal(saved.omega_rad_s, 7);
  assert.equal(saved.family.members.length, TABLE2_K.length);
  assert.deepEqual(saved.family.members.map((m) => m.K), TABLE2_K);
  assert.match((await hooks(page)).status ?? "", /Downloaded session\.json/);

  const curves = await downloadFrom(page, "menu_export_curves");
  assert.equal(curves.name, "curves.csv");
  const lines = curves.bytes.toString("utf8").trim().split("\n");
  assert.equal(lines[0], "omega,l,T0,T0_l,rho_c,kN");
  assert.ok(lines.length > 500, `${lines.length} lines`);
  for (const line of lines.slice(1)) {
    const v = line.split(",").map(Number);
    assert.equal(v.length, 6);
    // T0_l is the product of its two columns (Eq. 21).
    assert.ok(close(v[3], v[1] * v[2], 1e-9), line);
  }

  const png = await downloadFrom(page, "menu_export_png");
  assert.equal(png.name, "view.png");
  mkdirSync(ARTIFACTS, { recursive: true });
  writeFileSync(path.join(ARTIFACTS, "08-exported-view.png"), png.bytes);
  const img = PNG.sync.read(png.bytes);
  // The central view only: the canvas less the design panel and the menu bar.
  assert.ok(img.width > 0.6 * VIEWPORT.width && img.width < VIEWPORT.width, `width ${img.width}`);
  assert.ok(img.height > 0.75 * VIEWPORT.height && img.height < VIEWPORT.height, `height ${img.height}`);
  const stats = colourStats(img);
  assert.ok(stats.distinct > 100 && stats.topShare < 0.95, JSON.stringify(stats));
  await page.waitForFunction(() => /Downloaded view\.png/.test(window.__robustServo.status ?? ""), null, { timeout: 10_000 });

  // File > Copy share link: the page's address with the state's fragment, on the clipboard.
  await p.context.grantPermissions(["clipboard-read", "clipboard-write"], { origin: new URL(baseUrl).origin });
  await clickMenuItem(page, "menu_copy_link");
  await page.waitForFunction(() => /Share link copied/.test(window.__robustServo.status ?? ""), null, { timeout: 10_000 });
  const link = await page.evaluate(() => navigator.clipboard.readText());
  assert.equal(link, `${baseUrl}?renderer=webgl&telemetry#lambda=0.4&w=7&view=overview`);
  assertNoErrors(p);
  await p.context.close();
  // It opens the same state elsewhere.
  const q = await openPage(browser, link);
  await waitReady(q);
  const shared = await hooks(q.page);
  assert.deepEqual([shared.lambda, shared.omega, shared.view], [0.4, 7, "overview"]);
  assertNoErrors(q);
  await q.context.close();
});

test("the in-page benchmark (scripts/bench-web.sh) runs the app headless beside the page's own", async () => {
  const p = await openPage(browser, `${baseUrl}?renderer=webgl&telemetry#lambda=0.5&w=5&view=overview`);
  await waitReady(p);
  const r = await p.page.evaluate(() => window.__robustServoBench(4));
  assert.equal(r.frames, 4);
  for (const k of ["recompute", "ui", "tessellation", "frame"]) {
    for (const s of ["mean", "median", "worst"]) assert.ok(Number.isFinite(r[k][s]) && r[k][s] >= 0, `${k}.${s} = ${r[k][s]}`);
  }
  assert.ok(r.frame.worst >= r.ui.worst, JSON.stringify(r));
  // Its own copy of the app: the page's state is untouched.
  assert.equal((await hooks(p.page)).lambda, 0.5);
  assertNoErrors(p);
  await p.context.close();
});

test("a hand-written link sets family, lambda, w and view", async () => {
  const members = [
    { label: "light", K: 2.0, tau: 0.1, theta: 0.08 },
    { label: "heavy", amplitude_rev: 0.5, K: 3.0, tau: 0.3, theta: 0.12 },
  ];
  const family = base64url(JSON.stringify(members));
  const p = await openPage(
    browser,
    `${baseUrl}?renderer=webgl&telemetry#lambda=0.5&w=12&view=curves&family=${family}`,
    { viewport: WIDE },
  );
  await waitReady(p);
  const h = await hooks(p.page);
  assert.equal(h.lambda, 0.5);
  assert.equal(h.omega, 12);
  assert.equal(h.view, "curves");
  assert.ok(close(h.kc, kcOf(0.5, [2.0, 3.0])), `Kc = ${h.kc}, expected ${kcOf(0.5, [2.0, 3.0])}`);
  const img = await canvasImage(p.page, "04-hand-written-link");
  assert.ok(changedPixels(firstImage, img) > 5_000, "the curves view looks like the default view");
  assertNoErrors(p);
  await p.context.close();
});

test("the lambda slider held past either end stays at the end it shows; one spot, one value", async () => {
  const p = await openPage(browser, `${baseUrl}?renderer=webgl&telemetry`);
  await waitReady(p);
  const page = p.page;
  const r = (await hooks(page)).rects?.lambda_slider;
  assert.ok(r && r.width > 50, `no lambda_slider rect: ${JSON.stringify(r)}`);
  const box = await page.locator("#the_canvas_id").boundingBox();
  const y = box.y + r.y + r.height / 2;
  const at = (f) => box.x + r.x + f * r.width;
  // Press on the rail, drag past an end, hold there for two seconds, release.
  const holdPast = async (from, to) => {
    await page.mouse.move(from, y);
    await page.mouse.down();
    await page.mouse.move(to, y, { steps: 10 });
    const seen = [];
    for (let i = 0; i < 20; i++) {
      await page.waitForTimeout(100);
      await page.mouse.move(to + (i % 2), y);
      seen.push((await hooks(page)).lambda);
    }
    await page.mouse.up();
    return seen;
  };
  // The paper's family shows 0.05 .. 2 s (README).
  const right = await holdPast(at(0.3), box.x + r.x + r.width + 150);
  assert.ok(right.every((l) => l === 2), `held past the right end: ${right.join(", ")}`);
  const left = await holdPast(at(0.3), Math.max(box.x + 2, box.x + r.x - 150));
  assert.ok(left.every((l) => l === 0.05), `held past the left end: ${left.join(", ")}`);
  const click = async (f) => {
    await page.mouse.click(at(f), y);
    await page.waitForTimeout(300);
    return (await hooks(page)).lambda;
  };
  const once = await click(0.3);
  await click(0.6);
  assert.equal(await click(0.3), once, "two clicks at one spot give one value");
  assertNoErrors(p);
  await p.context.close();
});

test("a malformed link falls back to the defaults with a visible notice", async () => {
  const p = await openPage(browser, `${baseUrl}?renderer=webgl&telemetry#lambda=banana&view=nyquist`);
  await waitReady(p);
  const h = await hooks(p.page);
  assert.equal(h.lambda, DEFAULTS.lambda);
  assert.equal(h.omega, DEFAULTS.omega);
  assert.equal(h.view, DEFAULTS.view);
  assert.ok(close(h.kc, kcOf(DEFAULTS.lambda)));
  const notice = p.page.locator("#notice");
  assert.equal(await notice.isVisible(), true, "no notice");
  assert.match(await notice.textContent(), /could not be read.*lambda.*banana.*default/s);
  assert.match(h.notice ?? "", /could not be read/);
  await canvasImage(p.page, "05-malformed-link");
  // The URL now carries the state shown.
  await p.page.waitForFunction(() => location.hash === "#lambda=0.265&w=5&view=overview", null, { timeout: 5_000 });
  // A good link pasted into the same tab (hashchange) is applied and clears the notice.
  await p.page.evaluate(() => {
    location.hash = "#lambda=1&w=2&view=steps";
  });
  await p.page.waitForFunction(() => window.__robustServo.lambda === 1, null, { timeout: 10_000 });
  const h2 = await hooks(p.page);
  assert.equal(h2.omega, 2);
  assert.equal(h2.view, "steps");
  assert.equal(await notice.isHidden(), true, "the notice stayed after a good link");
  assertNoErrors(p);
  await p.context.close();
});

test("the worst case of the box: readouts that follow lambda, and below lambda_min an unstable member", async () => {
  const p = await openPage(browser, `${baseUrl}?renderer=webgl&telemetry#lambda=0.265&w=5&view=overview`);
  await waitReady(p);
  const h = await hooks(p.page);
  // GM = lambda / lambda_min (CDT); the figures for Table 2 at lambda = 0.265 (README, the worst case of the box).
  assert.ok(Math.abs(h.margins.gm - 0.265 / h.lambdaMinCdt) < 1e-9, JSON.stringify(h.margins));
  assert.ok(Math.abs(h.margins.pmDeg - 49.75) < 0.01 && Math.abs(h.margins.ms - 3.965) < 0.001, JSON.stringify(h.margins));
  assert.equal(h.worst.destabilising, false);
  assert.ok(h.worst.poleRe < 0);
  assert.ok(h.ladder.sampled <= h.ladder.cdt && h.ladder.cdt < h.ladder.disk && h.ladder.disk <= h.ladder.weight, JSON.stringify(h.ladder));
  const above = await canvasImage(p.page, "12-worst-case");
  // Below lambda_min (CDT): the worst member is unstable, Ms and Mt are infinite (null).
  await p.page.evaluate(() => {
    location.hash = "#lambda=0.15&w=13&view=overview";
  });
  await p.page.waitForFunction(() => window.__robustServo.lambda === 0.15, null, { timeout: 10_000 });
  const h2 = await hooks(p.page);
  assert.equal(h2.worst.destabilising, true);
  assert.ok(h2.worst.poleRe > 0, JSON.stringify(h2.worst));
  assert.equal(h2.margins.ms, null);
  assert.ok(h2.margins.gm < 1 && h2.margins.gm < h.margins.gm);
  const below = await canvasImage(p.page, "13-worst-case-below-lambda-min");
  assert.ok(changedPixels(above, below) > 5_000, "the view did not follow lambda");
  assertNoErrors(p);
  await p.context.close();
});

/// A closed-loop record of K e^{-theta s}/(s (tau s + 1)) under unity P control, sampled and
/// held at T = 8.4 ms (columns t,r,u,y), written here independently of the app: explicit
/// integration in 40 sub-steps per sample, the delayed held input looked up by time.
function syntheticRecord({ K, tau, theta }, levels, holdS) {
  const T = 0.0084;
  const sub = 40;
  const h = T / sub;
  const perLevel = Math.round(holdS / T);
  const u = [];
  let y = 0;
  let v = 0;
  const rows = ["t,r,u,y"];
  for (let k = 0; k < levels.length * perLevel; k++) {
    const r = levels[Math.floor(k / perLevel)];
    u.push(r - y);
    rows.push(`${(k * T).toFixed(6)},${r},${u[k]},${y}`);
    for (let j = 0; j < sub; j++) {
      const t = k * T + j * h;
      const idx = Math.floor((t - theta) / T + 1e-9);
      const ud = idx >= 0 ? u[idx] : 0;
      // Midpoint (RK2) step of y' = v, tau v' = K ud - v.
      const vm = v + (h / 2) * ((K * ud - v) / tau);
      y += h * vm;
      v += h * ((K * ud - vm) / tau);
    }
  }
  return rows.join("\n") + "\n";
}

/// Polls the hook until `done(h)`; returns the last hook.
async function watchJob(page, done, timeoutMs = 120_000) {
  const t0 = Date.now();
  for (;;) {
    const h = await hooks(page);
    if (done(h)) return h;
    assert.ok(Date.now() - t0 < timeoutMs, `the job did not finish: ${JSON.stringify(h)}`);
    await page.waitForTimeout(30);
  }
}

test("jobs: a record opened in the browser is identified in slices, the campaign runs with a progress bar", async () => {
  const p = await openPage(browser, `${baseUrl}?renderer=webgl&telemetry#lambda=0.265&w=5&view=family`);
  await waitReady(p);
  const page = p.page;
  const truth = { K: 2.6, tau: 0.25, theta: 0.1 };
  // Each level held 6 s: the loop is at rest again when the next experiment starts, as the
  // identification assumes (Section 2.1.2).
  const record = syntheticRecord(truth, [0, 0.25, 0.5, 0.25, 0, -0.25], 6);
  const [chooser] = await Promise.all([
    page.waitForEvent("filechooser", { timeout: 10_000 }),
    clickRect(page, (await hooks(page)).rects.open_record),
  ]);
  await chooser.setFiles({ name: "rec.csv", mimeType: "text/csv", buffer: Buffer.from(record) });
  await page.waitForFunction(() => window.__robustServo.recordSamples > 0, null, { timeout: 10_000 });
  assert.equal((await hooks(page)).status, "Opened rec.csv");

  await clickRect(page, (await hooks(page)).rects.identify_record);
  const fit = await watchJob(page, (h) => h.identified !== null || h.jobError !== null);
  assert.equal(fit.jobError, null);
  assert.equal(fit.identified.experiments, 5);
  for (const key of ["K", "tau", "theta"]) {
    const rel = Math.abs(fit.identified[key] / truth[key] - 1);
    assert.ok(rel < 0.005, `${key} = ${fit.identified[key]}, true ${truth[key]}`);
  }

  // The campaign: 8 amplitudes, simulated and fitted over many frames, the bar moving.
  const framesBefore = (await hooks(page)).frame;
  await clickRect(page, (await hooks(page)).rects.run_campaign);
  const run = await watchJob(page, (h) => h.campaignMembers !== null || h.jobError !== null);
  assert.equal(run.jobError, null);
  assert.equal(run.campaignMembers, 8);
  // Frame by frame (the app's frame log): the progress bar moved through several values.
  const log = (await page.evaluate(() => window.__robustServoFrameLog())).filter((r) => r[0] > framesBefore);
  const between = [...new Set(log.map((r) => r[4]).filter((x) => x > 0 && x < 1))];
  assert.ok(between.length >= 3, `progress by frame: ${JSON.stringify(log.map((r) => r[4]))}`);
  timings.campaign = await frameStats(page, framesBefore);
  await canvasImage(page, "07-campaign");

  // Beside Table 2: the RMS errors and the simulated family's lambda_min.
  const cal = (await hooks(page)).calibration;
  assert.ok(cal && cal.rmsK > 0 && cal.rmsK < 0.06 && cal.lambdaMinCdt > 0.15, JSON.stringify(cal));
  // The chain in one more click: its family, lambda = its lambda_min (disk), the steps.
  await clickRect(page, (await hooks(page)).rects.design_on_campaign);
  await page.waitForFunction(() => window.__robustServo.view === "steps", null, { timeout: 10_000 });
  const designed = await hooks(page);
  assert.equal(designed.members, 8);
  assert.equal(designed.lambdaMinDisk, cal.lambdaMinDisk);
  // Just above it, on the robust side (a relative 1e-6, as every snap to lambda_min).
  const above = designed.lambda / cal.lambdaMinDisk - 1;
  assert.ok(above > 0 && above < 2e-6, `lambda ${designed.lambda} against ${cal.lambdaMinDisk}`);
  // The servo's own limit, on request, far below both lambda_min. Its button is drawn once the
  // new family's steps are in, a frame or more after the view changed.
  await framesUntil(page, (h) => h.rects?.find_servo_limit?.width > 0, "the Find button");
  await clickRect(page, (await hooks(page)).rects.find_servo_limit);
  await page.waitForFunction(() => Array.isArray(window.__robustServo.servoLimit), null, { timeout: 30_000 });
  const limit = (await hooks(page)).servoLimit;
  assert.equal(limit.length, 3);
  assert.ok(limit[0].lambda > 0 && limit[0].lambda < designed.lambdaMinCdt / 5, JSON.stringify(limit));
  await canvasImage(page, "08-designed-on-the-campaign");
  assertNoErrors(p);
  await p.context.close();
});

/// Waits (at most 30 s) until `cond` holds of the app's hooks, the pointer moving at the
/// canvas's bottom edge to keep frames coming: an idle egui draws no frame, so a rect the next
/// frame would publish may otherwise never come.
async function framesUntil(page, cond, what) {
  const box = await page.locator("#the_canvas_id").boundingBox();
  const start = Date.now();
  for (let i = 0; !cond(await hooks(page)); i++) {
    assert.ok(Date.now() - start < 30_000, `${what}: not in 30 s of frames`);
    await page.mouse.move(box.x + box.width / 2 - (i % 2), box.y + box.height - 5);
    await page.waitForTimeout(50);
  }
}

/// Waits until the app has drawn two more frames (the pointer moves to keep frames coming).
async function twoFrames(page) {
  const shown = (await hooks(page)).frame;
  const box = await page.locator("#the_canvas_id").boundingBox();
  for (let i = 0; (await hooks(page)).frame < shown + 2; i++) {
    assert.ok(i < 100, "no frames");
    await page.mouse.move(box.x + box.width / 2 - (i % 2), box.y + box.height - 5);
    await page.waitForTimeout(20);
  }
}

test("a lesson link opens its step; Next goes on; the disk task is solved by dragging lambda", async () => {
  // The built-in lesson as shipped, read here from its file (not from the app).
  const lesson = JSON.parse(readFileSync(path.join(ROOT, "assets/lessons/paper.json"), "utf8"));
  const p = await openPage(browser, `${baseUrl}?renderer=webgl&telemetry#lesson=paper&step=3`);
  await waitReady(p);
  const page = p.page;
  let h = await hooks(page);
  const step3 = lesson.steps[2];
  assert.equal(h.lesson?.id, "paper", JSON.stringify(h.lesson));
  assert.equal(h.lesson.step, 3);
  assert.equal(h.lesson.title, step3.title);
  assert.equal(h.lambda, step3.state.lambda_s);
  assert.equal(h.omega, step3.state.omega_rad_s);
  assert.equal(h.view, step3.state.view);
  assert.ok(h.rects.lesson_title?.width > 0, "the lesson panel shows the title");
  await canvasImage(page, "14-lesson-step-3");
  // Next, by clicking, to the disk design step.
  const target = lesson.steps.findIndex((s) => s.id === "design-disk") + 1;
  while (h.lesson.step < target) {
    const at = h.lesson.step;
    await clickRect(page, h.rects.lesson_next);
    await page.waitForFunction((n) => window.__robustServo.lesson?.step === n + 1, at, { timeout: 10_000 });
    await twoFrames(page);
    h = await hooks(page);
  }
  assert.equal(h.lesson.stepId, "design-disk");
  assert.equal(h.lambda, lesson.steps[target - 1].state.lambda_s);
  assert.equal(h.lesson.outcome.solved, false);
  assert.match(h.lesson.outcome.feedback, /room to spare/);
  // The share link carries the lesson and step.
  assert.match(h.share, new RegExp(`^lesson=paper&step=${target}&`));
  // Drag the lambda handle from its place toward small lambda, then settle the drop point by
  // bisection on the rail: lambda grows with x, and the task asks for lambda_min (disk) within
  // 2 % above it (the paper: 0.2635 s).
  const box = await page.locator("#the_canvas_id").boundingBox();
  const r = h.rects.lambda_slider;
  const y = box.y + r.y + r.height / 2;
  const lambdaAt = async (x, from) => {
    const before = (await hooks(page)).lambda;
    await page.mouse.move(box.x + from, y);
    await page.mouse.down();
    await page.mouse.move(box.x + x, y, { steps: 6 });
    await page.mouse.up();
    await page.waitForFunction((l) => window.__robustServo.lambda !== l, before, { timeout: 2_000 }).catch(() => {});
    await twoFrames(page);
    return (await hooks(page)).lambda;
  };
  let lo = r.x + 2;
  let hi = r.x + 0.6 * r.width;
  let x = hi;
  const lambdaMin = h.lambdaMinDisk;
  assert.ok(Math.abs(lambdaMin - 0.2635) < 1e-4, `lambda_min disk ${lambdaMin}`);
  let lambda = await lambdaAt(x, r.x + 0.6 * r.width);
  for (let i = 0; i < 30; i++) {
    h = await hooks(page);
    if (h.lesson.outcome.solved) break;
    x = lambda < lambdaMin ? ((lo = x), (x + hi) / 2) : ((hi = x), (lo + x) / 2);
    lambda = await lambdaAt(x, x);
  }
  h = await hooks(page);
  assert.equal(h.lesson.outcome.solved, true, `lambda ${h.lambda}: ${h.lesson.outcome.feedback}`);
  assert.ok(h.lambda >= lambdaMin && h.lambda <= 1.02 * lambdaMin, `${h.lambda}`);
  assert.ok(h.lesson.solved.includes("paper/design-disk"), JSON.stringify(h.lesson.solved));
  await canvasImage(page, "15-lesson-task-solved");
  assertNoErrors(p);
  await p.context.close();
});

test("a page opened by a user publishes no telemetry", async () => {
  const p = await openPage(browser, baseUrl);
  await waitReady(p);
  const published = await p.page.evaluate(() => ({
    hooks: typeof window.__robustServo,
    log: typeof window.__robustServoFrameLog,
    bench: typeof window.__robustServoBench,
  }));
  assert.deepEqual(published, { hooks: "undefined", log: "undefined", bench: "undefined" });
  // The app still keeps the URL in step with the state (the share link of the view).
  await p.page.waitForFunction(() => location.hash.length > 1, null, { timeout: 5_000 });
  assertNoErrors(p);
  await p.context.close();
});

test("without ?renderer the app chooses by itself (WebGPU if an adapter is offered, else WebGL2)", async () => {
  const p = await openPage(browser, `${baseUrl}?telemetry`);
  await waitReady(p);
  const h = await hooks(p.page);
  const adapter = await p.page.evaluate(async () => !!(navigator.gpu && (await navigator.gpu.requestAdapter())));
  assert.equal(h.backend, adapter ? "WebGPU" : "WebGL2");
  assertNoErrors(p);
  await p.context.close();
});

test("a browser without WebGPU and WebGL2 gets an explanation, not a blank page", async () => {
  const p = await openPage(browser, baseUrl, {
    init: () => {
      delete Navigator.prototype.gpu;
      const original = HTMLCanvasElement.prototype.getContext;
      HTMLCanvasElement.prototype.getContext = function (kind, ...rest) {
        return /webgl|webgpu/.test(kind) ? null : original.call(this, kind, ...rest);
      };
    },
  });
  await p.page.waitForFunction(() => document.body.dataset.appError === "1", null, { timeout: 20_000 });
  const error = p.page.locator("#error");
  assert.equal(await error.isVisible(), true);
  assert.match(await error.textContent(), /neither WebGPU nor WebGL2/);
  assert.equal(await p.page.locator("#loading").isHidden(), true);
  await p.context.close();
});

test("a browser without WebAssembly SIMD gets an explanation, not a blank page", async () => {
  const p = await openPage(browser, `${baseUrl}?renderer=webgl&telemetry`, {
    // A browser whose WebAssembly validates nothing with SIMD in it (Safari before 16.4).
    init: () => {
      const validate = WebAssembly.validate.bind(WebAssembly);
      WebAssembly.validate = (bytes) => (new Uint8Array(bytes).includes(253) ? false : validate(bytes));
    },
  });
  await p.page.waitForFunction(() => document.body.dataset.appError === "1", null, { timeout: 20_000 });
  assert.equal(await p.page.locator("#error").isVisible(), true);
  assert.match(await p.page.locator("#error_text").textContent(), /WebAssembly SIMD.*Safari 16\.4/s);
  assert.equal(await p.page.locator("#loading").isHidden(), true);
  await p.context.close();
});

test("a failed download of the app shows the error box", async () => {
  const context = await browser.newContext({ viewport: VIEWPORT });
  const page = await context.newPage();
  await page.route("**/*.wasm", (route) => route.fulfill({ status: 404, body: "gone" }));
  await page.goto(`${baseUrl}?renderer=webgl&telemetry`);
  await page.waitForFunction(() => document.body.dataset.appError === "1", null, { timeout: 30_000 });
  assert.equal(await page.locator("#error").isVisible(), true);
  assert.match(await page.locator("#error_text").textContent(), /failed to load/i);
  await context.close();
});

test("the controller plane: the region is computed in the page, filled where it lies, kept by a drag of the point, renewed by a family change", async () => {
  const p = await openPage(browser, `${baseUrl}?renderer=webgl&telemetry#lambda=0.265&w=5&view=plane`);
  await waitReady(p);
  const { page } = p;
  /// Waits for a region newer than `generation` (the app counts them), then the frame's hooks.
  const waitRegion = async (generation) => {
    await page.waitForFunction(
      (g) => {
        const h = window.__robustServo;
        return h.region?.state === "ready" && h.region.generation > g && h.plane !== null;
      },
      generation,
      { timeout: READY_TIMEOUT_MS, polling: 100 },
    );
    return hooks(page);
  };
  const t0 = Date.now();
  const h = await waitRegion(0);
  timings.regionMs = Date.now() - t0;
  assert.equal(h.view, "plane");
  assert.equal(h.region.rays, 512);
  const { plot, xRange, yRange } = h.plane;
  const plotBox = [plot.x, plot.y, plot.x + plot.width, plot.y + plot.height].map(Math.round);
  const toCanvas = ([x, y]) => [
    plot.x + ((x - xRange[0]) / (xRange[1] - xRange[0])) * plot.width,
    plot.y + plot.height - ((y - yRange[0]) / (yRange[1] - yRange[0])) * plot.height,
  ];
  const pixel = (img, [x, y]) => {
    const i = (Math.round(y) * img.width + Math.round(x)) * 4;
    return [img.data[i], img.data[i + 1], img.data[i + 2]];
  };
  const near = (a, b) => a.every((v, k) => Math.abs(v - b[k]) <= 4);
  const img = await canvasImage(page, "region-01-plane");
  // Each of the three fills covers a good share of the plot.
  const counts = h.region.colors.map((c) => {
    let n = 0;
    for (let y = plotBox[1]; y < plotBox[3]; y++) {
      for (let x = plotBox[0]; x < plotBox[2]; x++) if (near(pixel(img, [x, y]), c)) n++;
    }
    return n;
  });
  assert.ok(counts.every((n) => n > 2_000), `pixels of each fill (nominal, box, disk): ${counts}`);
  // Kp < 0: the nominal loop is unstable (its characteristic quasi-polynomial
  // s (tau s + 1) + K (Kp + Kd s) e^{-theta s} is K Kp < 0 at s = 0 and grows without bound
  // along the positive real axis: a real root in the right half-plane), so no fill there.
  for (const share of [0.3, 0.6]) {
    const at = toCanvas([0.5 * xRange[0], share * yRange[1]]);
    const c = pixel(img, at);
    assert.ok(h.region.colors.every((f) => !near(c, f)), `a fill at Kp < 0 (${at}): ${c}`);
  }
  // Drag the design point with pointer events: it lands where released; the region stays.
  const box = await page.locator("#the_canvas_id").boundingBox();
  const from = h.plane.point;
  const targetPlane = [0.6 * h.design[0], 0.3 * h.design[1]];
  const to = toCanvas(targetPlane);
  await page.mouse.move(box.x + from.x, box.y + from.y);
  await page.mouse.down();
  await page.mouse.move(box.x + to[0], box.y + to[1], { steps: 12 });
  await page.mouse.up();
  await page.waitForFunction((d) => window.__robustServo.design[0] !== d, h.design[0], { timeout: 10_000 });
  const dragged = await hooks(page);
  for (const k of [0, 1]) {
    const span = k === 0 ? xRange[1] - xRange[0] : yRange[1] - yRange[0];
    assert.ok(
      Math.abs(dragged.design[k] - targetPlane[k]) <= 0.01 * span,
      `the point is at ${dragged.design}, released at ${targetPlane}`,
    );
  }
  assert.equal(dragged.region.state, "ready");
  assert.equal(dragged.region.generation, h.region.generation, "the drag recomputed the region");
  // Another family (a link pasted into the tab): a new region, other pixels in the plot.
  const members = [
    { label: "light", K: 2.0, tau: 0.1, theta: 0.08 },
    { label: "heavy", amplitude_rev: 0.5, K: 3.0, tau: 0.3, theta: 0.12 },
  ];
  const family = base64url(JSON.stringify(members));
  await page.evaluate((f) => {
    location.hash = `#lambda=0.265&w=5&view=plane&family=${f}`;
  }, family);
  const renewed = await waitRegion(dragged.region.generation);
  assert.equal(renewed.members, 2);
  const img2 = await canvasImage(page, "region-02-other-family");
  const changed = changedPixels(img, img2, plotBox);
  assert.ok(changed > 5_000, `only ${changed} pixels of the plot changed with the family`);
  assertNoErrors(p);
  await p.context.close();
});

test("WebGPU: the app starts on it where the browser has it", async (t) => {
  const gpuBrowser = await chromium.launch({
    executablePath: CHROMIUM,
    headless: true,
    args: [...BASE_ARGS, ...WEBGPU_ARGS],
  });
  try {
    const p = await openPage(gpuBrowser, `${baseUrl}?renderer=webgpu&telemetry`);
    const adapter = await p.page.evaluate(async () => !!(navigator.gpu && (await navigator.gpu.requestAdapter())));
    if (!adapter) {
      t.skip("this chromium offers no WebGPU adapter");
      return;
    }
    timings.webgpuLoadToReadyMs = Math.round(await waitReady(p));
    const h = await hooks(p.page);
    assert.equal(h.backend, "WebGPU");
    assert.ok(close(h.kc, kcOf(DEFAULTS.lambda)));
    assertNoErrors(p);
  } finally {
    await gpuBrowser.close();
  }
});
