// Drives Debian's chromium (headless, through puppeteer-core) against `rfdi console` serving a
// running realtime system:
//   node check_console.mjs URL RFDI_BIN DOMAIN VICTIM_PID [CHROMIUM]
// 1. the page connects and shows every service alive; the plots move (the state's step and the
//    drawn canvas change);
// 2. `rfdi inject` (run from here) makes a fault whose alert appears; Acknowledge is clicked and
//    the supervisor's confirmation is shown; the diagnosis with its candidates is shown;
// 3. VICTIM_PID (a service) is killed: the page says that service is not answering, and keeps
//    being served.
// Prints one JSON line with what it saw; exit 0 when every step held, 1 otherwise (the JSON says
// which step failed). Any console error or uncaught exception of the page fails it too.
import { execFileSync } from "node:child_process";
import puppeteer from "puppeteer-core";

const [url, rfdi, domain, victim, chromium = "/usr/bin/chromium"] = process.argv.slice(2);
if (!url || !rfdi || !domain || !victim) {
  console.error("usage: check_console.mjs URL RFDI_BIN DOMAIN VICTIM_PID [CHROMIUM]");
  process.exit(2);
}
const seen = { step: "start", errors: [] };
const fail = (why) => { throw new Error(why); };
const timeout = 60000;  // each wait; a loaded two-core machine is slow to start Chromium

const browser = await puppeteer.launch({
  executablePath: chromium,
  headless: true,
  timeout: 180000,
  // As root, Chromium runs only without its sandbox; /dev/shm may be small in containers.
  args: ["--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu"],
});
try {
  const page = await browser.newPage();
  page.on("console", (m) => { if (m.type() === "error") seen.errors.push(m.text()); });
  page.on("pageerror", (e) => seen.errors.push(String(e)));
  await page.goto(url, { waitUntil: "domcontentloaded", timeout });

  seen.step = "live";
  await page.waitForFunction(() => document.getElementById("conn").textContent === "live", { timeout });
  seen.step = "services";
  await page.waitForFunction(
    () => ["plant", "controller", "detector", "identifier", "supervisor", "recorder"].every((s) => {
      const tr = document.querySelector(`#services tr[data-service="${s}"]`);
      return tr && tr.className === "alive";
    }), { timeout });

  seen.step = "plots move";
  const snap = () => page.evaluate(() => ({
    k: window.rfdiStats.lastK, residuals: window.rfdiStats.residuals,
    q: document.getElementById("plot-q").toDataURL(),
    eps: (document.getElementById("plot-eps-1") || { toDataURL: () => "" }).toDataURL(),
  }));
  await page.waitForFunction(() => window.rfdiStats.residuals > 0, { timeout });
  const a = await snap();
  await page.waitForFunction((k) => window.rfdiStats.lastK > k + 500, { timeout }, a.k);
  const b = await snap();
  seen.steps_shown = [a.k, b.k];
  if (a.q === b.q) fail("the positions' plot did not change");
  if (a.eps === b.eps || b.eps === "") fail("the residual plot did not change");

  seen.step = "inject";
  seen.inject = execFileSync(rfdi, ["inject", "--fault", "joint=2,type=free_swinging", "--domain", domain],
                             { encoding: "utf8", timeout }).trim();
  seen.step = "alert";
  const id = await page.waitForFunction(() => {
    for (const li of document.querySelectorAll("#alerts li")) {
      if (li.querySelector(".text").textContent.startsWith("joint 2: fault detected") && li.querySelector("button.ack")) {
        return li.dataset.id;
      }
    }
    return null;
  }, { timeout }).then((h) => h.jsonValue());
  seen.alert = Number(id);
  seen.step = "acknowledge";
  await page.$eval("#who", (e) => { e.value = "browser-test"; });
  await page.click(`#alerts li[data-id="${id}"] button.ack`);
  await page.waitForFunction(
    (i) => document.querySelector(`#alerts li[data-id="${i}"] .ackstate`).textContent === "acknowledged by browser-test",
    { timeout }, id);
  seen.acknowledged = true;
  seen.step = "diagnosis";
  seen.diagnosis = await page.waitForFunction(() => {
    const d = document.querySelector('#diagnoses .diagnosis[data-joint="2"]');
    return d && d.textContent;
  }, { timeout }).then((h) => h.jsonValue());

  seen.step = "a service dies";
  process.kill(Number(victim), "SIGKILL");
  seen.lost = await page.waitForFunction(() => {
    const w = document.getElementById("warning");
    return w.style.display === "block" && w.textContent;
  }, { timeout }).then((h) => h.jsonValue());
  const k = await page.evaluate(() => window.rfdiStats.lastK);
  await page.waitForFunction((k0) => window.rfdiStats.lastK > k0, { timeout }, k);  // still served
  seen.step = "done";
  if (seen.errors.length) fail("the page logged errors");
} catch (e) {
  seen.failed = e.message;
  // What the page showed then, to tell why.
  seen.page = await browser.pages().then((p) => p[p.length - 1].evaluate(() => ({
    conn: document.getElementById("conn").textContent,
    services: [...document.querySelectorAll("#services tr")].map((tr) => tr.className + ": " + tr.innerText),
    warning: document.getElementById("warning").textContent,
    stats: window.rfdiStats,
  }))).catch((x) => String(x));
} finally {
  await browser.close();
}
console.log(JSON.stringify(seen));
process.exit(seen.failed ? 1 : 0);
