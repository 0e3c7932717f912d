// Opens an sdfkit preview page in headless Chromium (Debian's chromium, driven by
// puppeteer-core from .tools/) with every network request refused, and prints as JSON: the
// console errors and page errors, the requests that tried to leave the file, whether the page
// reported ready, the share of screenshot pixels that differ from the background colour, whether
// the wireframe toggle changed the picture, and the report table's rows.
// Usage: [PREVIEW_SCREENSHOT=shot.png] node scripts/check-preview.mjs PAGE.html [CHROMIUM]
import path from 'path';
import { fileURLToPath, pathToFileURL } from 'url';

const here = path.dirname(fileURLToPath(import.meta.url));
const puppeteer = (await import(pathToFileURL(path.join(here, '..', '.tools', 'node_modules', 'puppeteer-core', 'lib', 'esm', 'puppeteer', 'puppeteer-core.js')).href)).default;
const file = path.resolve(process.argv[2]);
const browser = await puppeteer.launch({
  executablePath: process.argv[3] || '/usr/bin/chromium',
  headless: true,
  args: ['--no-sandbox', '--use-angle=swiftshader', '--enable-unsafe-swiftshader', '--ignore-gpu-blocklist',
         '--disable-dev-shm-usage', '--window-size=800,600'],
});
const out = { console_errors: [], page_errors: [], network: [], ready: false, error: null };
try {
  const page = await browser.newPage();
  await page.setViewport({ width: 800, height: 600 });
  page.on('console', (m) => { if (m.type() === 'error') out.console_errors.push(m.text()); });
  page.on('pageerror', (e) => out.page_errors.push(String(e && e.message || e)));
  await page.setRequestInterception(true);
  page.on('request', (r) => {
    const u = r.url();
    if (u === pathToFileURL(file).href || u.startsWith('data:') || u.startsWith('blob:')) r.continue();
    else { out.network.push(u); r.abort(); }
  });
  await page.goto(pathToFileURL(file).href, { waitUntil: 'load', timeout: 120000 });
  await page.waitForFunction('window.sdfkitPreview && window.sdfkitPreview.ready', { timeout: 120000 });
  const state = await page.evaluate(() => window.sdfkitPreview);
  out.ready = true;
  out.error = state.error;
  const background = [0x20, 0x24, 0x2b];
  // The screenshot's pixels, decoded by the browser's 2D canvas (independent of the WebGL page).
  const stats = async (png) => {
    const probe = await browser.newPage();
    const r = await probe.evaluate(async (b64, bg) => {
      const img = new Image();
      img.src = 'data:image/png;base64,' + b64;
      await img.decode();
      const c = document.createElement('canvas');
      c.width = img.width; c.height = img.height;
      const g = c.getContext('2d');
      g.drawImage(img, 0, 0);
      const d = g.getImageData(0, 0, c.width, c.height).data;
      let differ = 0;
      for (let i = 0; i < d.length; i += 4)
        if (Math.abs(d[i] - bg[0]) + Math.abs(d[i + 1] - bg[1]) + Math.abs(d[i + 2] - bg[2]) > 24) ++differ;
      return { differ, pixels: d.length / 4, data: Array.from(d.filter((_, i) => i % 97 === 0)) };
    }, png, background);
    await probe.close();
    return r;
  };
  // PREVIEW_SCREENSHOT=FILE.png keeps a screenshot of the page (panel included) for a look.
  if (process.env.PREVIEW_SCREENSHOT) await page.screenshot({ path: process.env.PREVIEW_SCREENSHOT });
  const canvasBox = await (await page.$('#view')).boundingBox();
  const clip = { x: canvasBox.x, y: canvasBox.y, width: canvasBox.width, height: canvasBox.height };
  // The panel covers part of the canvas: hide it for the pixel count.
  await page.evaluate(() => { document.getElementById('panel').style.visibility = 'hidden'; });
  await new Promise((r) => setTimeout(r, 300));
  const shaded = await stats(await page.screenshot({ encoding: 'base64', clip }));
  out.foreground_fraction = shaded.differ / shaded.pixels;
  await page.evaluate(() => { document.getElementById('panel').style.visibility = 'visible'; });
  await page.click('#wireframe');
  await page.evaluate(() => { document.getElementById('panel').style.visibility = 'hidden'; });
  await page.evaluate(() => new Promise((r) => requestAnimationFrame(() => requestAnimationFrame(r))));
  await new Promise((r) => setTimeout(r, 300));
  const wire = await stats(await page.screenshot({ encoding: 'base64', clip }));
  out.wireframe_fraction = wire.differ / wire.pixels;
  out.wireframe_changed = wire.data.some((v, i) => v !== shaded.data[i]);
  out.report = await page.evaluate(() => Object.fromEntries(
      Array.from(document.querySelectorAll('#report tr')).map((tr) => [tr.cells[0].textContent, tr.cells[1].textContent])));
} catch (e) {
  out.error = String(e && e.message || e);
} finally {
  await browser.close();
}
console.log(JSON.stringify(out));
