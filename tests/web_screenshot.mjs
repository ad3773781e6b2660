// Headless Chromium (Debian's, driven by playwright-core) on the live view page: waits until the
// page has polled the state and drawn a track, screenshots it, prints what it shows as JSON.
// usage: node tests/web_screenshot.mjs URL OUT.png
import { chromium } from "playwright-core";

const [url, out] = process.argv.slice(2);
const browser = await chromium.launch({
  executablePath: process.env.CHROMIUM || "/usr/bin/chromium",
  args: ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
         "--disable-background-networking", "--disable-component-update", "--disable-sync"],
});
try {
  const page = await browser.newPage({ viewport: { width: 1280, height: 900 } });
  await page.goto(url);
  await page.waitForFunction(() => Number(document.body.dataset.polls || 0) >= 3 &&
                             Number(document.body.dataset.track || 0) > 1, null, { timeout: 20000 });
  await page.screenshot({ path: out });
  const shown = await page.evaluate(() => {
    const v = {};
    for (const td of document.querySelectorAll("td.v")) v[td.id.slice(2)] = td.textContent;
    const box = (id) => { const r = document.getElementById(id).getBoundingClientRect();
                          return [r.x, r.y, r.width, r.height]; };
    return { values: v, status: [...document.querySelectorAll("#status li")].map((li) => li.textContent),
             time: document.getElementById("time").textContent, records: document.body.dataset.records,
             track_points: Number(document.body.dataset.track), horizon: box("horizon"), track: box("track") };
  });
  console.log(JSON.stringify(shown));
} finally {
  await browser.close();
}
