// Open report.html in headless chromium (playwright-core, the system browser) and check
// the page works: console errors, requests, the canvas drawn, the scrubber, the plots.
// Usage: node check_page.mjs CHROMIUM FILE [SCREENSHOT]; prints JSON of what it saw.
import { chromium } from "playwright-core";
import { pathToFileURL } from "node:url";

const [executable, file, screenshot] = process.argv.slice(2);
const url = pathToFileURL(file).href;
const browser = await chromium.launch({
  executablePath: executable,
  headless: true,
  // As root chromium needs --no-sandbox; WebGL without a GPU comes from SwiftShader.
  args: ["--no-sandbox", "--use-angle=swiftshader", "--enable-unsafe-swiftshader",
    "--ignore-gpu-blocklist"],
});
const out = { errors: [], requests: [] };
try {
  const page = await browser.newPage({ viewport: { width: 1100, height: 900 } });
  page.on("console", (m) => { if (m.type() === "error") out.errors.push(m.text()); });
  page.on("pageerror", (e) => out.errors.push(String(e)));
  page.on("request", (r) => out.requests.push(r.url().slice(0, 200)));
  await page.goto(url, { waitUntil: "load" });
  // The player has loaded the glb once the scrubber's range is the clip's.
  await page.waitForFunction(() => Number(document.getElementById("scrub").max) !== 1,
    null, { timeout: 30000 });
  out.duration = Number(await page.$eval("#scrub", (s) => s.max));
  out.webgl = await page.evaluate(() => {
    const c = document.createElement("canvas");
    return Boolean(c.getContext("webgl2") || c.getContext("webgl"));
  });
  const canvas = page.locator("#view");
  // Pause, then show two times by moving the scrubber as a user would (input events).
  const scrubTo = async (t) => {
    await page.$eval("#scrub", (s, v) => {
      s.value = String(v);
      s.dispatchEvent(new Event("input", { bubbles: true }));
    }, t);
    // Two animation frames so the new pose is rendered.
    await page.evaluate(() => new Promise((r) =>
      requestAnimationFrame(() => requestAnimationFrame(r))));
    return {
      time: await page.$eval("#time", (e) => e.textContent),
      png: await canvas.screenshot(),
    };
  };
  const first = await scrubTo(0);
  const second = await scrubTo(out.duration * 0.6);
  out.times = [first.time, second.time];
  // Decoded and compared in a blank page of its own, so the report page's requests stay
  // its own: the colours in each shot, and the fraction of pixels that differ.
  const scratch = await browser.newPage();
  out.canvas = await scratch.evaluate(async ([a, b]) => {
    const read = async (b64) => {
      const img = new Image();
      img.src = "data:image/png;base64," + b64;
      await img.decode();
      const c = document.createElement("canvas");
      c.width = img.naturalWidth;
      c.height = img.naturalHeight;
      const g = c.getContext("2d");
      g.drawImage(img, 0, 0);
      return g.getImageData(0, 0, c.width, c.height);
    };
    const [da, db] = [await read(a), await read(b)];
    const colours = (d) => {
      const seen = new Set();
      for (let i = 0; i < d.length; i += 4) seen.add((d[i] << 16) | (d[i + 1] << 8) | d[i + 2]);
      return seen.size;
    };
    let changed = 0;
    for (let i = 0; i < da.data.length; i += 4) {
      if (da.data[i] !== db.data[i] || da.data[i + 1] !== db.data[i + 1]
          || da.data[i + 2] !== db.data[i + 2]) changed += 1;
    }
    return { width: da.width, height: da.height, colours: [colours(da.data), colours(db.data)],
      changed_fraction: changed / (da.width * da.height) };
  }, [first.png.toString("base64"), second.png.toString("base64")]);
  out.images = await page.$$eval("img", (imgs) => imgs.map((i) => ({
    id: i.id, complete: i.complete, naturalWidth: i.naturalWidth,
    naturalHeight: i.naturalHeight })));
  if (screenshot) {
    await scrubTo(out.duration * 0.5);
    await page.screenshot({ path: screenshot, fullPage: true });
  }
} finally {
  await browser.close();
}
console.log(JSON.stringify(out));
