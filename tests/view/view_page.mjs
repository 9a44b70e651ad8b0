// Drives Debian's headless Chromium (puppeteer-core) against a running excavator_view and writes
// what the page showed to a JSON file for view_check.py, which judges it against the bus.
//   node view_page.mjs live  URL OUT_DIR   the page while a bench runs: the samples it displayed
//                                          (every redraw's last sample), element boxes, screenshot;
//                                          then the run's end, as the page says it
//   node view_page.mjs fault URL OUT_DIR   when the status panel first showed a fault (Date.now())
//   node view_page.mjs log   URL OUT_DIR [FILE]   a log served by --log: scrub to the start, the
//                                          middle and the end; then open FILE with the page's
//                                          "open a candump log" (an upload) and look at its end
//   node view_page.mjs hold  URL OUT_DIR SECONDS   keep the page open that long (a user watching)
//   node view_page.mjs signals URL OUT_DIR  a log served with a vendor's DBC: the signals table,
//                                          the notice that replaces the charts, what is hidden
import fs from "node:fs";
import puppeteer from "puppeteer-core";

const [what, url, out] = process.argv.slice(2);
if (!["live", "fault", "log", "hold", "signals"].includes(what) || !url || !out) {
  console.error("usage: node view_page.mjs live|fault|log|hold|signals URL OUT_DIR [SECONDS | FILE]");
  process.exit(2);
}
const sleep = ms => new Promise(r => setTimeout(r, ms));
const browser = await puppeteer.launch({
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  headless: true,
  args: ["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"],
});
const result = { what, url, errors: [] };
try {
  const page = await browser.newPage();
  await page.setViewport({ width: 1400, height: 1000 });
  page.on("pageerror", e => result.errors.push("pageerror: " + e.message));
  page.on("console", m => { if (m.type() === "error") result.errors.push("console: " + m.text()); });
  const t0 = Date.now();
  const resp = await page.goto(url, { waitUntil: "domcontentloaded", timeout: 10000 });
  result.http_status = resp.status();
  const state = () => page.evaluate(() => window.viewTest);
  if (what === "live") {
    await page.waitForFunction(() => window.viewTest.samples > 0 && window.viewTest.last, { timeout: 15000 });
    result.first_data_ms = Date.now() - t0;
    // What the page displayed, every 100 ms for 3 s (its last sample and the panel's text).
    result.shown = [];
    for (let i = 0; i < 30; i++) {
      // One evaluation: the sample and the panel's text of the same redraw.
      result.shown.push(await page.evaluate(() => ({ at_ms: Date.now(), last: window.viewTest.last,
        redraws: window.viewTest.redraws, text: document.getElementById("last-cycle").textContent })));
      await sleep(100);
    }
    result.boxes = await page.evaluate(() => Object.fromEntries(
      ["chart-eps-n", "chart-eps-t", "chart-eps-phi", "chart-spool", "chart-dhat", "xy"].map(id => {
        const r = document.getElementById(id).getBoundingClientRect();
        return [id, [r.left, r.top, r.width, r.height]];
      })));
    result.mode_text = await page.$eval("#st-mode", e => e.textContent);
    await page.screenshot({ path: `${out}/screenshot.png` });
    // The run's end: the view's last event, then no retry (an EventSource would retry after 3 s,
    // to a port that is closed by then, and the console would say so).
    await page.waitForFunction(() => window.viewTest.ended, { timeout: 120000 });
    await sleep(4000);
    result.end_text = await page.$eval("#source", e => e.textContent);
    result.signals = (await state()).signals;
  } else if (what === "signals") {
    await page.waitForFunction(() => window.viewTest.signals !== null, { timeout: 15000 });
    await sleep(300);
    result.signals = (await state()).signals;
    result.table_rows = await page.$$eval("#signals tr", rows => rows.map(r => r.textContent));
    result.hidden = await page.evaluate(() => Object.fromEntries(
      ["charts", "controller-panel", "charts-off", "scrub"].map(id => [id, document.getElementById(id).hidden])));
    result.notice = await page.$eval("#charts-off", e => e.textContent);
    result.refused = await page.$$eval("#refused tr", rows => rows.map(r => [r.cells[0].textContent, r.cells[1].textContent]));
    await page.screenshot({ path: `${out}/signals.png`, fullPage: true });
  } else if (what === "hold") {
    await sleep(1000 * Number(process.argv[5] || 30));
    const s = await state();
    result.samples = s.samples;
    result.redraws = s.redraws;
  } else if (what === "fault") {
    await page.waitForFunction(() => window.viewTest.events > 0, { timeout: 15000 });
    await page.waitForFunction(() => window.viewTest.faultShownAt !== null, { timeout: 30000, polling: 10 });
    const s = await state();
    result.fault_shown_at_ms = s.faultShownAt;
    result.fault_cycle = s.faultShownCycle;
    result.fault_name = s.faultShownName;
    result.panel = await page.$eval("#st-first-fault", e => e.textContent);
    await page.screenshot({ path: `${out}/fault.png` });
  } else {
    await page.waitForFunction(() => window.viewTest.last !== null, { timeout: 15000 });
    result.source_text = await page.$eval("#source", e => e.textContent);
    const scrub = async pos => {
      await page.$eval("#scrub-pos", (e, p) => { e.value = p; e.dispatchEvent(new Event("input")); }, pos);
      await sleep(300);
      return (await state()).last;
    };
    const max = await page.$eval("#scrub-pos", e => Number(e.max));
    result.scrub_max = max;
    result.at_end = await scrub(max);
    result.at_start = await scrub(0);
    result.at_middle = await scrub(Math.floor(max / 2));
    result.scrub_text = await page.$eval("#scrub-time", e => e.textContent);
    await page.screenshot({ path: `${out}/log.png` });
    const upload = process.argv[5];
    if (upload) {
      const name = upload.split("/").pop();
      const input = await page.$("#log-file");
      await input.uploadFile(upload);
      await page.waitForFunction(n => document.getElementById("source").textContent.includes(n), { timeout: 20000 }, name);
      await sleep(300);
      result.uploaded = {
        file: upload,
        source_text: await page.$eval("#source", e => e.textContent),
        scrub_max: await page.$eval("#scrub-pos", e => Number(e.max)),
        at_end: (await state()).last,
      };
    }
  }
} catch (e) {
  result.errors.push("driver: " + e.message);
} finally {
  await browser.close();
  fs.writeFileSync(`${out}/${what}.json`, JSON.stringify(result, null, 1));
}
console.log(`view_page ${what}: ${result.errors.length ? result.errors.join("; ") : "done"}`);
process.exit(result.errors.length ? 1 : 0);
