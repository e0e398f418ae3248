// Loads a pbi run report (report.html) in headless Chromium through playwright-core and prints
// one JSON object: console errors and page errors, requests that left the machine's files, the
// number of timeline entries, and how much of the 3-D replay's canvas is drawn.
//
//   node check_report.cjs NODE_MODULES REPORT_HTML [SCREENSHOT.png]
//
// NODE_MODULES: the folder holding playwright-core (web/node_modules). Chromium: $CHROMIUM or
// /usr/bin/chromium, with the flags that work on a machine without network or GPU.
"use strict";
const path = require("path");
const [, , modules, report, screenshot] = process.argv;
const { chromium } = require(path.resolve(modules, "playwright-core"));

const FLAGS = ["--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
  "--disable-background-networking", "--disable-component-update", "--disable-sync",
  "--enable-unsafe-swiftshader"];

(async () => {
  const browser = await chromium.launch({
    executablePath: process.env.CHROMIUM || "/usr/bin/chromium", headless: true, args: FLAGS,
    timeout: 30000,
  });
  const out = { console_errors: [], page_errors: [], network: [] };
  try {
    const page = await browser.newPage({ viewport: { width: 1400, height: 1000 } });
    page.on("console", (m) => { if (m.type() === "error") out.console_errors.push(m.text()); });
    page.on("pageerror", (e) => out.page_errors.push(String(e)));
    page.on("request", (r) => {
      const u = r.url();
      if (!/^(file|blob|data):/.test(u)) out.network.push(u);
    });
    await page.goto("file://" + path.resolve(report), { waitUntil: "load", timeout: 30000 });
    await page.waitForFunction(() => document.documentElement.dataset.replay, null,
                               { timeout: 30000 });
    out.replay = await page.evaluate(() => document.documentElement.dataset.replay);
    out.timeline_steps = await page.locator("#timeline li.step").count();
    out.details = await page.locator("article.detail").count();
    out.figures = await page.locator("figure img").count();
    out.broken_images = await page.evaluate(() => [...document.images]
      .filter((i) => i.complete && i.naturalWidth === 0).map((i) => i.getAttribute("src")));
    if (out.replay === "drawn") {
      // seek to the middle of the run, then read the canvas back
      await page.evaluate(() => window.pbiReplay.show(Math.floor(window.pbiReplay.frames / 2)));
      out.canvas = await page.evaluate(() => {
        const c = document.getElementById("replay");
        const t = document.createElement("canvas");
        t.width = c.width; t.height = c.height;
        const g = t.getContext("2d");
        g.drawImage(c, 0, 0);
        const d = g.getImageData(0, 0, t.width, t.height).data;
        const bg = [0xdf, 0xe4, 0xea];
        let drawn = 0, colours = new Set();
        for (let i = 0; i < d.length; i += 4) {
          if (Math.abs(d[i] - bg[0]) + Math.abs(d[i + 1] - bg[1]) + Math.abs(d[i + 2] - bg[2]) > 30) drawn++;
          colours.add((d[i] >> 4) * 256 + (d[i + 1] >> 4) * 16 + (d[i + 2] >> 4));
        }
        return { width: t.width, height: t.height, drawn_fraction: drawn / (d.length / 4),
                 colours: colours.size };
      });
      out.frames = await page.evaluate(() => window.pbiReplay.frames);
    }
    // a click on the last timeline entry seeks the replay into that step
    const n = out.timeline_steps;
    if (n > 0) {
      await page.locator("#timeline li.step").nth(n - 1).click();
      out.clock = await page.locator("#clock").textContent().catch(() => null);
      out.current = await page.evaluate(() => {
        const li = document.querySelector("#timeline li.step.current");
        return li ? li.dataset.step : null;
      });
    }
    if (screenshot) await page.screenshot({ path: screenshot, fullPage: true });
  } finally {
    await browser.close();
  }
  process.stdout.write(JSON.stringify(out) + "\n");
})().catch((e) => { process.stderr.write(String(e && e.stack || e) + "\n"); process.exit(1); });
