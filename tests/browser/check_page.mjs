// Loads a page in Debian's chromium (headless, through puppeteer-core) and reports whether it
// loaded cleanly:  node check_page.mjs URL [CHROMIUM]
// Prints one JSON line: the images on the page, those that did not load, the requests that
// failed, and every console error or uncaught exception. Exit 0 when there is none of the last
// three and at least one image, 1 otherwise.
import puppeteer from "puppeteer-core";

const [url, chromium = "/usr/bin/chromium"] = process.argv.slice(2);
if (!url) {
  console.error("usage: check_page.mjs URL [CHROMIUM]");
  process.exit(2);
}
const seen = { url, images: 0, broken: [], failed_requests: [], errors: [] };
const browser = await puppeteer.launch({
  executablePath: chromium,
  headless: true,
  timeout: 180000,  // a loaded two-core machine is slow to start Chromium
  args: ["--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu", "--allow-file-access-from-files"],
});
try {
  const page = await browser.newPage();
  page.on("console", (m) => { if (m.type() === "error") seen.errors.push(m.text()); });
  page.on("pageerror", (e) => seen.errors.push(String(e)));
  page.on("requestfailed", (r) => seen.failed_requests.push(r.url() + ": " + r.failure().errorText));
  await page.goto(url, { waitUntil: "load", timeout: 60000 });
  const images = await page.evaluate(() =>
    [...document.images].map((i) => ({ src: i.getAttribute("src"), ok: i.complete && i.naturalWidth > 0 })));
  seen.images = images.length;
  seen.broken = images.filter((i) => !i.ok).map((i) => i.src);
  seen.title = await page.title();
} catch (e) {
  seen.errors.push(String(e));
} finally {
  await browser.close();
}
console.log(JSON.stringify(seen));
process.exit(seen.images > 0 && !seen.broken.length && !seen.failed_requests.length && !seen.errors.length ? 0 : 1);
