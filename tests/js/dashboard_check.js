// Drives the hdf3d dashboard in a real headless Chromium (puppeteer-core over the DevTools
// protocol) for tests/dashboard_browser.rs and scripts/screenshots.sh: waits until the fleet
// table lists CAMERAS cameras, all alive, and every bird's-eye view has drawn boxes; counts each
// view's pixels in the class colours; opens the settings of TARGET, submits REFUSED (a change
// the daemon refuses) and reads the error shown, then ACCEPTED and reads the result. Prints one
// JSON object; with SCREENSHOT, saves a full-page PNG after the refused change.
//
//   node tests/js/dashboard_check.js URL CHROMIUM CAMERAS TARGET REFUSED ACCEPTED [SCREENSHOT]
"use strict";

const puppeteer = require("puppeteer-core");

const [url, chromium, cameras, target, refused, accepted, screenshot] = process.argv.slice(2);
const want = Number(cameras);

(async () => {
  const browser = await puppeteer.launch({
    executablePath: chromium,
    headless: true,
    args: ["--no-sandbox", "--disable-gpu", "--disable-dev-shm-usage"],
  });
  try {
    const page = await browser.newPage();
    await page.setViewport({ width: 1280, height: 900 });
    const errors = [];
    page.on("pageerror", (e) => errors.push(String(e)));
    await page.goto(url, { waitUntil: "load" });
    await page.waitForFunction(
      (n) => document.querySelectorAll("#fleet tbody tr").length === n &&
        [...document.querySelectorAll("#fleet tbody tr")].every((tr) => tr.children[2].textContent === "yes") &&
        // fps is known (and above 0) once a camera's status has seen two published frames.
        [...document.querySelectorAll("#fleet tbody tr")].every((tr) => Number(tr.children[3].textContent) > 0) &&
        document.querySelectorAll("#views canvas").length === n &&
        [...document.querySelectorAll("#views canvas")].every((c) => Number(c.dataset.boxes) > 0),
      { timeout: 20000 }, want);
    const rows = await page.$$eval("#fleet tbody tr", (trs) =>
      trs.map((tr) => [...tr.children].slice(0, 9).map((td) => td.textContent)));
    const views = await page.$$eval("#views .view", (vs) => vs.map((v) => {
      const c = v.querySelector("canvas");
      const px = c.getContext("2d").getImageData(0, 0, c.width, c.height).data;
      const palette = { pallet: [86, 180, 233], stillage: [204, 121, 167] };
      const counts = {};
      for (const [name, [r, g, b]] of Object.entries(palette)) {
        let n = 0;
        // Drawn at 85 % over the dark background: within a few levels of the blend.
        const br = 0.85 * r + 0.15 * 16, bg = 0.85 * g + 0.15 * 22, bb = 0.85 * b + 0.15 * 28;
        for (let i = 0; i < px.length; i += 4) {
          if (Math.abs(px[i] - br) < 4 && Math.abs(px[i + 1] - bg) < 4 && Math.abs(px[i + 2] - bb) < 4) n++;
        }
        counts[name] = n;
      }
      return { camera: v.dataset.camera, boxes: Number(c.dataset.boxes), pixels: counts };
    }));

    await page.click(`#fleet tbody tr[data-camera="${target}"] button.open-settings`);
    await page.waitForFunction(() => document.getElementById("settings-config").textContent.includes("classes"),
      { timeout: 10000 });
    const config = JSON.parse(await page.$eval("#settings-config", (e) => e.textContent));
    await page.type("#settings-change", refused);
    await page.click("#settings-submit");
    await page.waitForSelector("#settings-error:not([hidden])", { timeout: 10000 });
    const refusedText = await page.$eval("#settings-error", (e) => e.textContent);
    if (screenshot) await page.screenshot({ path: screenshot, fullPage: true });
    await page.$eval("#settings-change", (e) => { e.value = ""; });
    await page.type("#settings-change", accepted);
    await page.click("#settings-submit");
    await page.waitForSelector("#settings-ok:not([hidden])", { timeout: 10000 });
    const after = JSON.parse(await page.$eval("#settings-config", (e) => e.textContent));
    console.log(JSON.stringify({ rows, views, config, refused: refusedText, accepted: after, errors }));
  } finally {
    await browser.close();
  }
})().catch((e) => {
  console.error("dashboard_check: " + (e && e.stack ? e.stack : e));
  process.exit(1);
});
