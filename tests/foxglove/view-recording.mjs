// Opens MCAP recordings in a real Foxglove Studio 1.48 web build in headless
// Chromium, imports a layout through the app's own Import button, and reports
// what the app shows, as a user would read it.
//
//   node view-recording.mjs --layout LAYOUT.json --out DIR [--expect-states NAME=COUNT ...] NAME=FILE.mcap [NAME=FILE.mcap ...]
//
// The Plot panels fill progressively: Foxglove preloads a recording in
// blocks (its BlockLoader, shown as the grey ranges on the timeline), and a
// plot's data is whatever blocks are in when it is read. A plot read as soon
// as it has *some* data can miss the last block (52 of 53 state samples).
// So the plots are read until they have settled: the timeline's loading
// indicator is gone, two consecutive reads (1 s apart) are identical, and,
// with --expect-states NAME=COUNT (the file's state count, counted by the
// caller), every series of a `/plant/state.FIELD` path has COUNT points. If
// they do not settle within PLOT_SETTLE_MS the last read is reported as it
// is (with plotsSettled: false), so a sample that is really missing is
// still reported missing, only later.
//
// Foxglove 1.48 can also leave a hole in the block data for good when the
// imported layout changes its subscriptions while the blocks load: every
// series of some topics then shows a gap (one NaN separator, a few points
// missing; 1 run in 4 of the double integrator's, the same file complete
// in each of 3 views after). Plots that stay incomplete, identical and not
// loading for STUCK_READS reads are therefore read again after a reload
// of the page (the imported layout stays current, so the file then loads
// with the layout's subscriptions from the start), at most MAX_RELOADS
// times; the report keeps what each earlier view showed (plotHoles).
//
// Prints one JSON object: { viewer, recordings: { NAME: report } }. Each
// report holds the Data source sidebar (current source, start / end time and
// duration as shown and in ms, the problems, every topic with its schema and
// message count), the data of every Plot panel (from the panel's own
// "Download plot data as CSV" button), the errors the 3D panel lists in its
// settings, and the screenshots written to DIR/NAME/. It asserts nothing:
// tests/foxglove_viewer.rs compares the report with the file. Exit code 1
// when the viewer cannot be driven at all (no browser, page never loads).
import puppeteer from "puppeteer-core";
import fs from "node:fs";
import path from "node:path";
import { fileURLToPath } from "node:url";
import { serve } from "./server.mjs";

const HERE = path.dirname(fileURLToPath(import.meta.url));
const STUDIO = path.join(HERE, "node_modules/@foxglove/studio-base");
const CHROMIUM = process.env.CHROMIUM ?? "/usr/bin/chromium";
const VIEWPORT = { width: 1600, height: 1000 };
// Where the screenshot for the docs is taken, as a fraction of the timeline.
const MID_RUN = 0.45;
// How long the plots may take to settle (see the top of the file).
const PLOT_SETTLE_MS = 90_000;
// Identical incomplete reads (1 s apart, not loading) that mean a hole.
const STUCK_READS = 10;
// Reloads of the page for plots with a hole (see the top of the file).
const MAX_RELOADS = 2;

const T0 = Date.now();
/// Progress on stderr (stdout carries the JSON report).
const progress = (text) => console.error(`[${((Date.now() - T0) / 1000).toFixed(1)} s] ${text}`);
const sleep = (ms) => new Promise((resolve) => setTimeout(resolve, ms));

function parseArgs(argv) {
  const args = { recordings: [], expectStates: {} };
  for (let i = 0; i < argv.length; i++) {
    if (argv[i] === "--layout") args.layout = path.resolve(argv[++i]);
    else if (argv[i] === "--out") args.out = path.resolve(argv[++i]);
    else if (argv[i] === "--expect-states") {
      const [name, count] = (argv[++i] ?? "").split("=");
      if (!name || !/^\d+$/.test(count ?? "")) throw new Error(`expected --expect-states NAME=COUNT, got '${argv[i]}'`);
      args.expectStates[name] = Number(count);
    } else {
      const [name, file] = argv[i].split("=");
      if (!name || !file) throw new Error(`expected NAME=FILE.mcap, got '${argv[i]}'`);
      args.recordings.push({ name, file: path.resolve(file) });
    }
  }
  if (!args.layout || !args.out || args.recordings.length === 0) {
    throw new Error("usage: view-recording.mjs --layout LAYOUT.json --out DIR NAME=FILE.mcap ...");
  }
  return args;
}

/// Polls `probe` (async, returns a value or undefined) until it returns
/// something or `ms` pass; returns the last value (maybe undefined).
async function poll(probe, ms, every = 250) {
  const until = Date.now() + ms;
  for (;;) {
    const value = await probe();
    if (value !== undefined || Date.now() > until) return value;
    await sleep(every);
  }
}

/// "2026-12-16 6:25:42.043 PM UTC" (the sidebar's format with the UTC
/// timezone setting) -> ms since the Unix epoch.
function parseShownTime(text) {
  const m = /^(\d{4})-(\d\d)-(\d\d) (\d{1,2}):(\d\d):(\d\d)\.(\d{3}) (AM|PM) UTC$/.exec(text);
  if (!m) return undefined;
  const [, y, mo, d, h12, mi, s, ms, ampm] = m;
  const h = (Number(h12) % 12) + (ampm === "PM" ? 12 : 0);
  return Date.UTC(Number(y), Number(mo) - 1, Number(d), h, Number(mi), Number(s), Number(ms));
}

/// "0:00:02.345" (hours:minutes:seconds.ms) -> ms.
function parseShownDuration(text) {
  const m = /^(\d+):(\d\d):(\d\d)\.(\d{3})$/.exec(text);
  if (!m) return undefined;
  return ((Number(m[1]) * 60 + Number(m[2])) * 60 + Number(m[3])) * 1000 + Number(m[4]);
}

/// Foxglove's plot CSV (columns: x, receive time, header.stamp, topic, value)
/// -> { label: { points, finite } }.
function summarizeCsv(csv) {
  const series = {};
  for (const line of csv.split("\n").slice(1)) {
    if (line === "") continue;
    const cols = line.split(",");
    const label = cols[3];
    const value = Number(cols[4]);
    series[label] ??= { points: 0, finite: 0 };
    series[label].points += 1;
    if (cols[4] !== "" && Number.isFinite(value)) series[label].finite += 1;
  }
  return series;
}

class Viewer {
  static async start(layoutFile) {
    const recordings = new Map();
    const server = await serve((p) => {
      if (p === "/") return path.join(HERE, "page/index.html");
      if (p === "/app.js") return path.join(HERE, "page/app.js");
      if (p === "/react.production.min.js") return path.join(HERE, "node_modules/react/umd", p);
      if (p === "/react-dom.production.min.js") return path.join(HERE, "node_modules/react-dom/umd", p);
      if (p.startsWith("/assets/")) return path.join(STUDIO, path.normalize(p));
      if (p === "/layout/foxglove-layout.json") return layoutFile;
      const recording = /^\/recordings\/([^/]+)\.mcap$/.exec(p);
      return recording ? recordings.get(recording[1]) : undefined;
    });
    const browser = await puppeteer.launch({
      executablePath: CHROMIUM,
      headless: true,
      defaultViewport: VIEWPORT,
      args: [
        "--no-sandbox",
        // WebGL (the 3D panel) through SwiftShader, no GPU needed
        "--use-angle=swiftshader",
        "--enable-unsafe-swiftshader",
        "--ignore-gpu-blocklist",
        // the network is closed: no update checks or sync
        "--disable-background-networking",
        "--disable-component-update",
        "--disable-sync",
        "--no-first-run",
      ],
    });
    return new Viewer(server, browser, recordings);
  }

  constructor(server, browser, recordings) {
    this.server = server;
    this.browser = browser;
    this.recordings = recordings;
    this.stateSeries = new Set();
    this.expectStates = {};
  }

  async close() {
    await this.browser.close();
    this.server.close();
  }

  /// Opens one recording in a fresh browser context (no stored layouts or
  /// settings) and reads what the app shows.
  async view(name, file, outDir) {
    fs.mkdirSync(outDir, { recursive: true });
    this.recordings.set(name, file);
    const context = await this.browser.createBrowserContext();
    const page = await context.newPage();
    const consoleLog = fs.createWriteStream(path.join(outDir, "console.txt"));
    page.on("console", (m) => consoleLog.write(`[${m.type()}] ${m.text()}\n`));
    page.on("pageerror", (e) => consoleLog.write(`[pageerror] ${e.stack ?? e}\n`));
    const report = { file, screenshots: [] };
    const shot = async (label) => {
      const file = path.join(outDir, `${String(report.screenshots.length + 1).padStart(2, "0")}-${label}.png`);
      await page.screenshot({ path: file });
      report.screenshots.push(file);
    };
    try {
      await installHooks(page, `${this.server.url}/layout/foxglove-layout.json`);
      const fileUrl = `${this.server.url}/recordings/${name}.mcap`;
      // Loading the app's bundle takes longer than puppeteer's default 30 s
      // on a loaded 2-core machine (one CI-like run: "Navigation timeout of
      // 30000 ms exceeded"); the app's own readiness is waited for below.
      await page.goto(`${this.server.url}/?ds=remote-file&ds.url=${encodeURIComponent(fileUrl)}`, { timeout: 120_000 });
      await page.waitForSelector('button[title="Layouts"]', { timeout: 120_000 });
      progress(`${name}: app loaded`);

      // The user's path: Layouts sidebar -> Import layout -> pick the file.
      await clickWhenReady(page, 'button[title="Layouts"]');
      await clickWhenReady(page, '[aria-label="Import layout"]');
      await page.waitForSelector('[data-testid^="panel-mouseenter-container Plot!"]', { timeout: 30_000 });
      report.layoutPanels = await page.$$eval('[data-testid^="panel-mouseenter-container "]', (els) =>
        els.map((e) => e.dataset.testid.replace("panel-mouseenter-container ", "")));

      // Plots: read until they have settled (see the top of the file).
      report.plotHoles = [];
      for (;;) {
        Object.assign(report, await readSettledPlots(page, this.stateSeries, this.expectStates[name]));
        if (!report.plotsStuck || report.plotHoles.length >= MAX_RELOADS) break;
        report.plotHoles.push(pointCounts(report.plots));
        progress(`${name}: the plots kept a hole (${JSON.stringify(report.plotHoles.at(-1))}): reloading the page`);
        await shot("plot-hole");
        await page.reload({ timeout: 120_000 });
        await page.waitForSelector('[data-testid^="panel-mouseenter-container Plot!"]', { timeout: 120_000 });
      }
      progress(`${name}: layout imported, plots read ${report.plotReads.length} times, settled: ${report.plotsSettled}`);
      await shot("layout-imported");
      report.threeDErrorsAtOpen = await readThreeDErrors(page);

      // Data source sidebar: source, times, topics, problems.
      await clickWhenReady(page, 'button[title="Data source"]');
      await poll(() => page.evaluate(() => {
        const shown = [...document.querySelectorAll('[data-topic-stat="count"]')].length;
        return shown > 0 || document.body.innerText.includes("Problems") ? true : undefined;
      }), 20_000);
      await sleep(500);
      Object.assign(report, await readDataSource(page));
      report.startTimeMs = parseShownTime(report.startTime);
      report.endTimeMs = parseShownTime(report.endTime);
      report.durationMs = parseShownDuration(report.duration);
      await clickTab(page, "Topics");
      report.topics = await readTopics(page);
      await shot("data-source-topics");
      await clickTab(page, "Problems");
      await sleep(300);
      report.problems = await readProblems(page);
      await shot("data-source-problems");
      await clickWhenReady(page, 'button[title="Data source"]'); // close: the layout gets the full width

      // Mid-run (the picture for the docs), then the end of the run.
      report.midRunTime = await seek(page, MID_RUN);
      await sleep(3000);
      await shot("mid-run");
      report.threeDErrorsMidRun = await readThreeDErrors(page);
      report.endRunTime = await seek(page, 0.999);
      await sleep(2000);
      await shot("end-of-run");
      progress(`${name}: done`);
    } finally {
      consoleLog.end();
      await context.close();
    }
    return report;
  }
}

/// Answers the app's window.showOpenFilePicker() with the layout file (the
/// same code path as a user picking it: name -> layout name, text -> JSON),
/// and keeps every file the app "downloads" (the plot CSVs) in
/// window.__downloads instead of saving it.
async function installHooks(page, layoutUrl) {
  await page.evaluateOnNewDocument((layoutUrl) => {
    window.showOpenFilePicker = async () => {
      const blob = await (await fetch(layoutUrl)).blob();
      const file = new File([blob], "foxglove-layout.json", { type: "application/json" });
      return [{ kind: "file", name: file.name, getFile: async () => file }];
    };
    const blobs = new Map();
    const createObjectURL = URL.createObjectURL.bind(URL);
    URL.createObjectURL = (blob) => {
      const url = createObjectURL(blob);
      blobs.set(url, blob);
      return url;
    };
    window.__downloads = [];
    const click = HTMLAnchorElement.prototype.click;
    HTMLAnchorElement.prototype.click = function () {
      const blob = this.hasAttribute("download") ? blobs.get(this.href) : undefined;
      if (!blob) return click.call(this);
      window.__downloads.push({ name: this.getAttribute("download"), text: blob.text() });
    };
  }, layoutUrl);
}

/// `panel id \u0000 series label` of every Plot series of the layout whose
/// path is a simple `/plant/state.FIELD` (one point per state sample).
function stateSeriesOf(layoutFile) {
  const layout = JSON.parse(fs.readFileSync(layoutFile, "utf8"));
  const series = new Set();
  for (const [id, config] of Object.entries(layout.configById ?? {})) {
    if (!id.startsWith("Plot!")) continue;
    for (const { value = "", label } of config.paths ?? []) {
      if (/^\/plant\/state\.\w+$/.test(value)) series.add(`${id}\u0000${label ?? value}`);
    }
  }
  return series;
}

/// Whether the timeline still shows Foxglove's loading indicator (the
/// player is initializing or buffering).
async function timelineLoading(page) {
  return page.evaluate(() => document.querySelector('[class*="ProgressPlot-loadingIndicator"]') !== null);
}

/// `{ panel: { label: [points, finite] } }` of a plots read.
function pointCounts(plots) {
  return Object.fromEntries(plots.map((p) => [p.panel,
    Object.fromEntries(Object.entries(p.series).map(([label, s]) => [label, [s.points, s.finite]]))]));
}

/// Reads the plots until they have settled (see the top of the file) or
/// PLOT_SETTLE_MS pass. Returns { plots, plotsSettled, plotsStuck,
/// plotReads }, where plotReads is the history: ms since the first read
/// and the points of each state series, so a report shows how the data
/// came in; plotsStuck: the reads stayed incomplete, identical and not
/// loading for STUCK_READS reads (a hole: see the top of the file).
async function readSettledPlots(page, stateSeries, expectedStates) {
  const started = Date.now();
  const reads = [];
  let previous;
  let unchanged = 0;
  for (;;) {
    const loading = await timelineLoading(page);
    const plots = await readPlots(page);
    const key = JSON.stringify(plots);
    const statePoints = [];
    for (const plot of plots) {
      for (const [label, s] of Object.entries(plot.series)) {
        if (stateSeries.has(`${plot.panel}\u0000${label}`)) statePoints.push(s.points, s.finite);
      }
    }
    reads.push({ ms: Date.now() - started, loading, statePoints });
    const hasData = plots.length > 0 && plots.every((p) => Object.values(p.series).some((s) => s.finite > 1));
    const complete = expectedStates === undefined
      ? statePoints.length > 0 || stateSeries.size === 0
      : statePoints.length === 2 * stateSeries.size && statePoints.every((n) => n === expectedStates);
    const settled = !loading && hasData && complete && key === previous;
    unchanged = !loading && key === previous ? unchanged + 1 : 0;
    const stuck = !settled && unchanged >= STUCK_READS;
    if (settled || stuck || Date.now() - started > PLOT_SETTLE_MS) {
      return { plots, plotsSettled: settled, plotsStuck: stuck, plotReads: reads };
    }
    previous = key;
    await sleep(1000);
  }
}

/// Every Plot panel's data, through its "Download plot data as CSV" button.
async function readPlots(page) {
  const panels = await page.$$('[data-testid^="panel-mouseenter-container Plot!"]');
  const plots = [];
  for (const panel of panels) {
    const id = await panel.evaluate((e) => e.dataset.testid.replace("panel-mouseenter-container ", ""));
    const button = await panel.$('button[title="Download plot data as CSV"]');
    if (!button) {
      plots.push({ panel: id, series: {}, error: "no download button" });
      continue;
    }
    await panel.hover();
    await button.click();
    const csv = await page.evaluate(async () => {
      const download = window.__downloads.pop();
      return download ? await download.text : undefined;
    });
    plots.push({ panel: id, series: csv === undefined ? {} : summarizeCsv(csv) });
  }
  return plots;
}

async function readDataSource(page) {
  return page.evaluate(() => {
    const field = (label) => {
      const overline = [...document.querySelectorAll(".MuiTypography-overline")].find(
        (e) => e.textContent.trim().toLowerCase() === label);
      const value = overline?.nextElementSibling;
      // innerText keeps the line break between date and time as a space;
      // the source is one string (its parts are separate elements)
      return (label === "current source" ? value?.textContent : value?.innerText)?.replace(/\s+/g, " ").trim();
    };
    return {
      currentSource: field("current source"),
      startTime: field("start time"),
      endTime: field("end time"),
      duration: field("duration"),
    };
  });
}

async function clickTab(page, name) {
  const tabs = await page.$$('[role="tab"]');
  for (const tab of tabs) {
    if ((await tab.evaluate((e) => e.textContent.trim())).startsWith(name)) {
      await tab.click();
      return;
    }
  }
  throw new Error(`no ${name} tab in the Data source sidebar`);
}

async function readTopics(page) {
  return page.evaluate(() =>
    [...document.querySelectorAll('[data-topic-stat="count"]')].map((count) => {
      const item = count.closest("li");
      const [topic, schema] = [...item.querySelectorAll("span[title]")].map((s) => s.title);
      return { topic, schema, count: Number(count.textContent.replace(/,/g, "")) };
    }));
}

/// The Problems tab: its badge (the number after "Problems", absent when
/// there are none) and the text of every listed problem.
async function readProblems(page) {
  return page.evaluate(() => {
    const tab = [...document.querySelectorAll('[role="tab"]')].find((t) => t.textContent.startsWith("Problems"));
    const badge = tab?.textContent.replace("Problems", "").trim();
    const panel = tab?.closest(".MuiTabs-root")?.parentElement;
    const list = panel ? [...panel.querySelectorAll("li")].map((li) => li.innerText.replace(/\s+/g, " ").trim()) : [];
    return { badge: badge === "" ? 0 : Number(badge), listed: list };
  });
}

/// Clicks the timeline at `fraction` of its width, as a user drags the
/// scrubber; returns the playback time shown after the seek (undefined
/// when there is no timeline).
async function seek(page, fraction) {
  const slider = await page.$('[class*="Slider-root"]');
  const box = await slider?.boundingBox();
  if (!box) return undefined; // no timeline: nothing was loaded
  await page.mouse.click(box.x + box.width * fraction, box.y + box.height / 2);
  // off the timeline, so its hover tooltip does not cover the plots
  await page.mouse.move(box.x + box.width * 0.25, VIEWPORT.height / 2);
  await sleep(500);
  return page.$eval('[data-testid="PlaybackTime-text"] input', (e) => e.value).catch(() => undefined);
}

/// Errors the 3D panel lists in its settings tree (for example "Missing
/// transform from frame <world> to frame <robot>"): the panel's settings
/// are opened and each error icon hovered for its tooltip.
async function readThreeDErrors(page) {
  const panel = await page.$('[data-testid^="panel-mouseenter-container 3D!"]');
  if (!panel) return ["no 3D panel in the layout"];
  await panel.hover();
  const gear = await panel.$('[data-testid="SettingsIcon"]');
  if (!gear) return ["no settings button on the 3D panel"];
  await gear.click();
  await sleep(1500);
  const errors = [];
  for (const icon of await page.$$('[data-testid="ErrorIcon"]')) {
    const row = await icon.evaluate((e) => e.closest("[title]")?.title ?? "");
    await icon.hover();
    await sleep(400);
    const tip = await page.evaluate(() =>
      [...document.querySelectorAll('[role="tooltip"]')].map((t) => t.innerText.trim()).join(" "));
    errors.push(`${row}: ${tip}`.trim());
  }
  await page.click('button[title="Panel settings"]'); // close the settings sidebar again
  await sleep(500);
  return errors;
}

const args = parseArgs(process.argv.slice(2));
for (const required of [CHROMIUM, STUDIO]) {
  if (!fs.existsSync(required)) {
    console.error(`${required} missing: run bash .ci/setup.d/20-foxglove-viewer.sh`);
    process.exit(1);
  }
}
const viewer = await Viewer.start(args.layout);
viewer.stateSeries = stateSeriesOf(args.layout);
viewer.expectStates = args.expectStates;
const recordings = {};
try {
  for (const { name, file } of args.recordings) {
    const started = Date.now();
    recordings[name] = await viewer.view(name, file, path.join(args.out, name));
    recordings[name].viewSeconds = (Date.now() - started) / 1000;
  }
} finally {
  await viewer.close();
}
const studioVersion = JSON.parse(fs.readFileSync(path.join(STUDIO, "package.json"))).version;
console.log(JSON.stringify({ viewer: `Foxglove Studio ${studioVersion} (web)`, recordings }, null, 1));

/// Clicks `selector` once it is visible and laid out. A sidebar that is still
/// opening has the element in the DOM but not yet clickable ("Node is either
/// not clickable or not an Element"): wait and try again, up to 60 s (10 s
/// failed one of five runs at load 22 on 2 cores, on the Layouts button).
async function clickWhenReady(page, selector) {
  const deadline = Date.now() + 60_000;
  for (;;) {
    try {
      await page.waitForSelector(selector, { visible: true, timeout: 10_000 });
      await page.click(selector);
      return;
    } catch (error) {
      if (Date.now() > deadline) throw new Error(`clicking ${selector}: ${error.message}`);
      await new Promise((resolve) => setTimeout(resolve, 250));
    }
  }
}
