#!/usr/bin/python3
"""The portal in a real browser: headless Chromium driven by Selenium (chromium-driver).

Starts emotion-server (SQLite in a temporary folder, port 0) and emotion-web (port 0), makes the
accounts with emotionctl, records a finished session with emotion-agent's simulated player, then:
a therapist signs in, opens the patient, the progress chart and the session's report (the SVG
charts have their bars and curves), downloads the CSV and parses it, watches a live session while
a simulated agent streams (the canvas changes, it is redrawn 30 times a second or more, the
milestone counter advances, a heading reset reaches the agent), and is refused another
therapist's patient. A second browser as the player sees only their own data. Every page passes an
accessibility check run in the page (labels on inputs, contrast, headings in order) and is saved
as a screenshot (portal-NAME.png).

Usage: browser_test.py BUILD_DIR SCREENSHOT_DIR
Exits 77 (skipped) only when Chromium, its driver or Selenium is missing.
"""
import csv
import datetime
import io
import os
import re
import shutil
import subprocess
import sys
import tempfile
import time

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
sys.dont_write_bytecode = True  # no __pycache__ in the source tree
from harness import check, finish, read_port  # noqa: E402

try:
    from selenium import webdriver
    from selenium.webdriver.chrome.service import Service
    from selenium.webdriver.common.action_chains import ActionChains
    from selenium.webdriver.common.by import By
except ImportError:
    print("browser test: python3-selenium is not installed (deploy/install-deps.sh installs it)")
    sys.exit(77)

CHROMIUM = shutil.which("chromium")
DRIVER = shutil.which("chromedriver")
if not CHROMIUM or not DRIVER:
    print("browser test: chromium or chromium-driver is not installed (deploy/install-deps.sh installs them)")
    sys.exit(77)

BUILD, SHOTS = sys.argv[1], sys.argv[2]
SERVER = os.path.join(BUILD, "server", "emotion-server")
WEB = os.path.join(BUILD, "client", "web", "emotion-web")
AGENT = os.path.join(BUILD, "capture-agent", "emotion-agent")
CTL = os.path.join(BUILD, "client", "emotionctl", "emotionctl")
PASSWORD = "correct horse battery"

# Runs in the page; returns a list of problems (empty: the page passes). WCAG 2.1 AA contrast
# (4.5:1, 3:1 for large text), a label for every field a person fills in, one h1 and no heading
# level skipped, a language on the page, a name on every image.
A11Y_CHECK = r"""
const problems = [];
if (!document.documentElement.lang) problems.push('the page has no lang');
const lum = (c) => {
  const m = c.match(/rgba?\(([\d.]+), ([\d.]+), ([\d.]+)(?:, ([\d.]+))?\)/);
  if (!m) return null;
  const f = (v) => { v /= 255; return v <= 0.03928 ? v / 12.92 : Math.pow((v + 0.055) / 1.055, 2.4); };
  return { l: 0.2126 * f(+m[1]) + 0.7152 * f(+m[2]) + 0.0722 * f(+m[3]), a: m[4] === undefined ? 1 : +m[4] };
};
const background = (el) => {
  for (let e = el; e; e = e.parentElement) {
    const b = lum(getComputedStyle(e).backgroundColor);
    if (b && b.a > 0.5) return b.l;
  }
  return 1;
};
for (const el of document.querySelectorAll('body *')) {
  const own = Array.from(el.childNodes).some((n) => n.nodeType === 3 && n.textContent.trim());
  if (!own || el.closest('svg') || el.offsetParent === null) continue;
  const st = getComputedStyle(el);
  const fg = lum(st.color);
  if (!fg) continue;
  const bg = background(el);
  const ratio = (Math.max(fg.l, bg) + 0.05) / (Math.min(fg.l, bg) + 0.05);
  const size = parseFloat(st.fontSize), bold = +st.fontWeight >= 700;
  const need = size >= 24 || (bold && size >= 18.66) ? 3 : 4.5;
  if (ratio < need) problems.push('contrast ' + ratio.toFixed(2) + ' of "' + el.textContent.trim().slice(0, 30) + '"');
}
for (const f of document.querySelectorAll('input, select, textarea')) {
  if (['hidden', 'submit', 'button'].includes(f.type)) continue;
  const labelled = (f.id && document.querySelector('label[for="' + f.id + '"]')) || f.getAttribute('aria-label');
  if (!labelled) problems.push('a field without a label: ' + (f.name || f.id));
}
const levels = Array.from(document.querySelectorAll('h1,h2,h3,h4,h5,h6')).map((h) => +h.tagName[1]);
if (levels.filter((l) => l === 1).length !== 1) problems.push('not exactly one h1');
for (let i = 1; i < levels.length; i++) {
  if (levels[i] > levels[i - 1] + 1) problems.push('heading h' + levels[i] + ' after h' + levels[i - 1]);
}
for (const img of document.querySelectorAll('img, svg[role=img], canvas')) {
  if (!img.getAttribute('alt') && !img.getAttribute('aria-label') && !img.querySelector('title')) {
    problems.push('an image without a name: ' + (img.id || img.tagName));
  }
}
return problems;
"""





def wait_for(predicate, timeout, what):
    end = time.time() + timeout
    while time.time() < end:
        try:
            if predicate():
                return True
        except Exception:  # a page still loading
            pass
        time.sleep(0.1)
    check(False, what + " (timed out after %d s)" % timeout)
    return False




def browser(downloads):
    options = webdriver.ChromeOptions()
    options.binary_location = CHROMIUM
    for a in ("--headless=new", "--no-sandbox", "--disable-dev-shm-usage", "--disable-gpu",
              "--window-size=1280,900", "--disable-background-timer-throttling",
              "--disable-renderer-backgrounding"):
        options.add_argument(a)
    options.add_experimental_option("prefs", {"download.default_directory": downloads,
                                              "download.prompt_for_download": False})
    d = webdriver.Chrome(service=Service(DRIVER), options=options)
    d.execute_cdp_cmd("Page.setDownloadBehavior", {"behavior": "allow", "downloadPath": downloads})
    d.set_page_load_timeout(60)
    return d


def page(d, name):
    """Checks the page's accessibility and saves its screenshot as SHOTS/name.png."""
    problems = d.execute_script(A11Y_CHECK)
    check(not problems, "%s: accessible (%s)" % (name, "; ".join(problems[:5]) or "no problems"))
    height = d.execute_script("return Math.min(4000, document.documentElement.scrollHeight)")
    d.set_window_size(1280, max(700, height))
    d.save_screenshot(os.path.join(SHOTS, "portal-" + name + ".png"))
    d.set_window_size(1280, 900)


def sign_in(d, base, name):
    d.get(base + "/login")
    d.find_element(By.ID, "name").send_keys(name)
    d.find_element(By.ID, "password").send_keys(PASSWORD)
    d.find_element(By.CSS_SELECTOR, "input[type=submit]").click()
    wait_for(lambda: "/login" not in d.current_url, 20, name + " is signed in")


def routine_editor(d, base, session):
    """The routine editor on a finished session's take: propose, move the cursor, add, remove and
    drag milestones, check with the server, then save and assign."""
    d.get(base + "/sessions/%s" % session)
    d.find_element(By.ID, "make-routine").click()
    wait_for(lambda: int(d.find_element(By.ID, "editor").get_attribute("data-frames") or 0) > 100, 30,
             "the editor loads the take's timeline")
    d.find_element(By.CSS_SELECTOR, "#like option[value='sun-salutation']").click()
    d.find_element(By.XPATH, "//button[contains(., 'Propose again')]").click()
    wait_for(lambda: "like=sun-salutation" in d.current_url and
             int(d.find_element(By.ID, "editor").get_attribute("data-frames") or 0) > 100, 30,
             "the proposal like the sun salutation")
    rows = lambda: d.find_elements(By.CSS_SELECTOR, "#milestones fieldset.milestone")
    proposed = len(rows())
    check(proposed >= 8, "the sun salutation's milestones are proposed from the holds (%d)" % proposed)

    def names_in_order():
        ats = d.find_elements(By.CSS_SELECTOR, "#milestones input.at")
        times = [float(a.get_attribute("value")) for a in ats]
        names = [a.get_attribute("name") for a in ats]
        return names == ["m%d_at" % k for k in range(len(ats))] and times == sorted(times)

    # The cursor: a press on the timeline moves it, and the body is drawn there.
    line = d.find_element(By.ID, "timeline")
    before = d.execute_script("return document.getElementById('editor-body').toDataURL()")
    cursor0 = d.find_element(By.ID, "cursor").get_attribute("value")
    width = line.size["width"]
    ActionChains(d).move_to_element_with_offset(line, int(width * 0.37) - width // 2, 30 - line.size["height"] // 2) \
        .click().perform()
    wait_for(lambda: d.find_element(By.ID, "cursor").get_attribute("value") != cursor0, 5,
             "a press on the timeline moves the cursor")
    after = d.execute_script("return document.getElementById('editor-body').toDataURL()")
    check(before != after, "the body is drawn at the cursor")

    # Add at the cursor, then remove the first: the rows stay numbered in time order.
    at = "%.2f" % float(d.find_element(By.ID, "cursor").get_attribute("value"))
    d.find_element(By.ID, "add-milestone").click()
    check(len(rows()) == proposed + 1, "a milestone is added")
    check(at in [a.get_attribute("value") for a in d.find_elements(By.CSS_SELECTOR, "#milestones input.at")],
          "the new milestone is at the cursor (%s)" % at)
    check(names_in_order(), "the rows are numbered in time order after the add")
    check(d.find_element(By.ID, "timeline").get_attribute("data-marks") == str(proposed + 1),
          "the timeline marks every milestone")
    rows()[0].find_element(By.CSS_SELECTOR, "button.remove").click()
    check(len(rows()) == proposed, "a milestone is removed")
    check(names_in_order(), "the rows are renumbered after the remove")

    # Drag milestone 2's mark to the right on the timeline.
    first_at = d.find_element(By.ID, "m1_at")
    t_before = float(first_at.get_attribute("value"))
    x = d.execute_script("""
      const line = document.getElementById('timeline'), r = line.getBoundingClientRect();
      const times = Array.from(document.querySelectorAll('#milestones input.at')).map(i => +i.value);
      const slider = document.getElementById('cursor');
      const a = +slider.min, b = +slider.max;
      return (times[1] - a) / (b - a) * r.width;""")
    ActionChains(d).move_to_element_with_offset(line, int(x) - width // 2, 0).click_and_hold() \
        .move_by_offset(6, 0).move_by_offset(6, 0).release().perform()
    moved = [float(a.get_attribute("value")) for a in d.find_elements(By.CSS_SELECTOR, "#milestones input.at")]
    check(any(abs(t - t_before) > 0.05 for t in moved) and names_in_order(),
          "a dragged mark moves its milestone (was %.2f s)" % t_before)

    d.find_element(By.ID, "routine-id").clear()
    d.find_element(By.ID, "routine-id").send_keys("ther-salute")
    d.find_element(By.XPATH, "//button[@value='check']").click()
    wait_for(lambda: "checks out" in d.find_element(By.ID, "editor-notice").text, 30,
             "the server checks the routine")
    wait_for(lambda: int(d.find_element(By.ID, "editor").get_attribute("data-frames") or 0) > 100, 30,
             "the checked page draws the take again")
    page(d, "routine-editor")
    d.find_element(By.CSS_SELECTOR, "#assign option:nth-child(2)").click()
    d.find_element(By.XPATH, "//button[@value='save']").click()
    wait_for(lambda: "/routines?saved=ther-salute" in d.current_url, 30, "the routine is saved")
    check("assigned it to" in d.find_element(By.ID, "saved").text, "and assigned")
    check("ther-salute" in d.find_element(By.ID, "routines").text, "the routines list has it")


def main():
    os.makedirs(SHOTS, exist_ok=True)
    tmp = tempfile.mkdtemp(prefix="emotion-browser-")
    procs = []
    drivers = []

    def start(args, log):
        p = subprocess.Popen(args, stdout=open(os.path.join(tmp, log), "w"), stderr=subprocess.STDOUT)
        procs.append(p)
        return p

    try:
        db = os.path.join(tmp, "emotion.db")
        subprocess.run([SERVER, "--create-admin", "admin", "--db", db, "--insecure-fast-password-hashing"],
                       input=PASSWORD + "\n", text=True, check=True, stdout=subprocess.DEVNULL)
        server = start([SERVER, "--listen", "127.0.0.1:0", "--db", db, "--port-file", os.path.join(tmp, "sport"),
                        "--insecure-fast-password-hashing"], "server.log")
        addr = "127.0.0.1:%d" % read_port(os.path.join(tmp, "sport"), server)
        web = start([WEB, "--server", addr, "--listen", "127.0.0.1:0", "--port-file", os.path.join(tmp, "wport")],
                    "web.log")
        base = "http://127.0.0.1:%d" % read_port(os.path.join(tmp, "wport"), web)

        pw = os.path.join(tmp, "pw")
        with open(pw, "w") as f:
            f.write(PASSWORD + "\n")

        def ctl(who, *args):
            out = subprocess.run([CTL, "--server", addr, "--token-file", os.path.join(tmp, who + ".token")] + list(args),
                                 capture_output=True, text=True)
            if out.returncode != 0:
                raise RuntimeError("emotionctl %s: %s" % (" ".join(args), out.stderr))
            return out.stdout

        ctl("admin", "login", "--user", "admin", "--password-file", pw)
        for name, role in (("ther", "therapist"), ("uma", "therapist"), ("pat", "player"), ("quinn", "player")):
            ctl("admin", "account", "create", name, "--role", role, "--password-file", pw)
        ctl("admin", "assign", "ther", "pat")
        ctl("admin", "assign", "uma", "quinn")
        ctl("pat", "login", "--user", "pat", "--password-file", pw)
        ids = {}
        for line in ctl("admin", "patients").splitlines():
            m = re.match(r"\s*(\d+)\s+(\S+)", line)
            if m:
                ids[m.group(2)] = m.group(1)

        def perform(speed, spool):
            out = ctl("pat", "session", "start", "sun-salutation", "--mode", "live")
            sid = re.search(r"session (\d+) started", out).group(1)
            agent = start([AGENT, "--server", addr, "--token-file", os.path.join(tmp, "pat.token"), "--source",
                           "sim:noise=0.3", "--spool", os.path.join(tmp, spool), "--speed", str(speed),
                           "--local-listen", "off"], "agent-%s.log" % sid)
            return sid, agent

        # A finished session first, fast.
        done, agent = perform(16, "fast.spool")
        end = time.time() + 180
        while time.time() < end and "finished" not in ctl("pat", "session", "show", done).splitlines()[1]:
            time.sleep(0.5)
        agent.terminate()
        agent.wait()
        check("finished" in ctl("pat", "session", "show", done).splitlines()[1], "the first session finished")

        downloads = os.path.join(tmp, "downloads")
        os.makedirs(downloads)
        d = browser(downloads)
        drivers.append(d)

        d.get(base + "/login")
        check(d.title == "Sign in - E-Motion", "the sign-in page")
        page(d, "sign-in")
        d.find_element(By.ID, "name").send_keys("ther")
        d.find_element(By.ID, "password").send_keys("wrong password")
        d.find_element(By.CSS_SELECTOR, "input[type=submit]").click()
        wait_for(lambda: d.find_element(By.ID, "login-error").text == "The name or password is wrong.", 10,
                 "a wrong password is refused with the one message")
        d.find_element(By.ID, "password").send_keys(PASSWORD)
        d.find_element(By.CSS_SELECTOR, "input[type=submit]").click()
        wait_for(lambda: d.current_url.endswith("/patients"), 20, "the therapist lands on their patients")
        rows = d.find_elements(By.CSS_SELECTOR, "#patients tbody tr")
        check(len(rows) == 1 and "pat" in rows[0].text, "the list holds pat alone")
        check("quinn" not in d.page_source, "another therapist's patient is not listed")
        page(d, "patients")

        d.find_element(By.LINK_TEXT, "pat").click()
        wait_for(lambda: d.find_element(By.ID, "patient-name").text == "pat", 10, "the patient's page")
        curves = d.find_elements(By.CSS_SELECTOR, "#progress-chart polyline.curve")
        check(len(curves) == 4, "the progress chart has its four score curves")
        check(len(d.find_elements(By.CSS_SELECTOR, "#poses tbody tr")) == 12, "the twelve milestone poses are named")
        page(d, "patient")

        # The home programme: the therapist prescribes on the patient's page, in the browser.
        check(d.find_element(By.ID, "no-programme"), "nothing is prescribed yet")
        d.find_element(By.CSS_SELECTOR, "#routine_0 option[value='sun-salutation']").click()
        d.find_element(By.ID, "tolerance_0").clear()
        d.find_element(By.ID, "tolerance_0").send_keys("18")
        d.find_element(By.ID, "frequency_days").click()
        for day in ("day_mon", "day_wed", "day_fri"):
            d.find_element(By.ID, day).click()
        today = datetime.date.today()
        for field, day in (("from", today - datetime.timedelta(days=14)), ("until", today + datetime.timedelta(days=60))):
            d.execute_script("arguments[0].value = arguments[1]", d.find_element(By.ID, field), day.isoformat())
        d.find_element(By.ID, "progression").click()
        d.find_element(By.CSS_SELECTOR, "#prescribe input[type=submit]").click()
        wait_for(lambda: "Version 1, prescribed" in d.find_element(By.ID, "programme-now").text, 10,
                 "the prescription is saved and shown")
        check("on Mon, Wed, Fri" in d.find_element(By.ID, "programme-now").text, "on the days chosen")
        check(len(d.find_elements(By.CSS_SELECTOR, "#adherence-chart rect.due")) == 8, "the adherence chart has eight weeks")
        check("sun-salutation at 18\u00b0" in d.find_element(By.ID, "versions").text, "the version is listed")
        page(d, "programme")
        d.get(base + "/patients")
        check("%" in d.find_element(By.CSS_SELECTOR, "#patients tbody tr").text, "the list shows adherence")
        d.get(base + "/patients/" + ids["pat"])

        d.find_element(By.CSS_SELECTOR, "#sessions a[href='/sessions/%s']" % done).click()
        wait_for(lambda: d.find_elements(By.ID, "scores-chart"), 20, "the session's report")
        bars = d.find_elements(By.CSS_SELECTOR, "#scores-chart rect.bar")
        check(len(bars) >= 12 * 3, "the scores chart has its bars (%d)" % len(bars))
        drawn = d.execute_script("return Array.from(document.querySelectorAll('#curves polyline.curve'))"
                                 ".filter(p => p.getAttribute('points').trim().split(' ').length > 10).length")
        check(drawn >= 2, "the joint-angle charts have their curves (%d)" % drawn)
        check(len(d.find_elements(By.CSS_SELECTOR, "#smoothness-chart rect.bar")) > 0, "the smoothness chart has bars")
        page(d, "session-report")

        d.find_element(By.LINK_TEXT, "CSV").click()
        csv_path = os.path.join(downloads, "session-%s.csv" % done)
        wait_for(lambda: os.path.exists(csv_path) and not any(n.endswith(".crdownload") for n in os.listdir(downloads)),
                 30, "the CSV is downloaded")
        rows = list(csv.reader(io.open(csv_path, newline="")))
        frames = int(re.search(r"(\d+) frames", ctl("pat", "session", "show", done)).group(1)) \
            if re.search(r"(\d+) frames", ctl("pat", "session", "show", done)) else None
        check(rows[0][:3] == ["time_s", "milestone", "pelvis_qw"] and len(rows[0]) == 42, "the CSV's header")
        times = [float(r[0]) for r in rows[1:]]
        check(len(times) > 1000 and all(b >= a for a, b in zip(times, times[1:])),
              "the CSV's %d rows are in time order" % len(times))
        if frames is not None:
            check(len(times) == frames, "the CSV holds every stored frame")

        routine_editor(d, base, done)

        d.get(base + "/patients/" + ids["quinn"])
        check(d.title.startswith("Not allowed"), "another therapist's patient is refused")
        page(d, "refused")

        # Live: a second session, streamed in real time while the therapist watches.
        live, agent = perform(1, "live.spool")
        d.get(base + "/patients/" + ids["pat"])
        wait_for(lambda: d.find_element(By.ID, "live-now"), 20, "the patient's page offers the live session")
        d.find_element(By.LINK_TEXT, "Watch it live").click()
        wait_for(lambda: int(d.find_element(By.ID, "live").get_attribute("data-frames")) > 20, 30,
                 "frames reach the live page")
        first = d.execute_script("return document.getElementById('live-canvas').toDataURL()")
        count0 = int(d.find_element(By.ID, "live-canvas").get_attribute("data-drawn") or 0)
        t0 = time.time()
        time.sleep(3)
        count1 = int(d.find_element(By.ID, "live-canvas").get_attribute("data-drawn") or 0)
        rate = (count1 - count0) / (time.time() - t0)
        second = d.execute_script("return document.getElementById('live-canvas').toDataURL()")
        check(first != second, "the canvas changes as the player moves")
        check(rate >= 30, "the canvas is redrawn %.0f times a second (at least 30)" % rate)
        start_done = int(d.find_element(By.ID, "live").get_attribute("data-completed"))
        wait_for(lambda: int(d.find_element(By.ID, "live").get_attribute("data-completed")) > start_done, 90,
                 "the milestone counter advances")
        check(d.find_element(By.ID, "milestones-done").text != "0", "the page shows the milestones held")
        d.find_element(By.XPATH, "//button[contains(., 'Heading reset')]").click()
        wait_for(lambda: "on its way" in d.find_element(By.ID, "reset-status").text, 10,
                 "a heading reset reaches the agent")
        page(d, "live")
        agent.terminate()
        agent.wait()

        # The player: their own data only.
        p = browser(downloads)
        drivers.append(p)
        sign_in(p, base, "pat")
        check(p.current_url.endswith("/patients/" + ids["pat"]), "the player lands on their own sessions")
        check(len(p.find_elements(By.CSS_SELECTOR, "#sessions tbody tr")) == 2, "the player sees their two sessions")
        check("Version 1" in p.find_element(By.ID, "programme-now").text, "the player sees their programme")
        check(not p.find_elements(By.ID, "prescribe"), "the player has no prescription form")
        check(not p.find_elements(By.LINK_TEXT, "Admin"), "the player has no admin link")
        page(p, "player")
        p.get(base + "/patients/" + ids["quinn"])
        check(p.title.startswith("Not allowed"), "the player is refused another player's page")
        p.get(base + "/patients")
        check(p.current_url.endswith("/patients/" + ids["pat"]), "the player's patient list is themselves")
        p.get(base + "/admin")
        check(p.title.startswith("Not allowed"), "the player is refused the admin page")

        # The admin's page.
        a = browser(downloads)
        drivers.append(a)
        sign_in(a, base, "admin")
        a.get(base + "/admin")
        check(len(a.find_elements(By.CSS_SELECTOR, "#accounts tbody tr")) == 5, "the admin sees every account")
        page(a, "admin")
    except Exception as e:  # a failure to set up is a failure, with what went wrong
        check(False, "the test ran through: %r" % e)
    finally:
        for d in drivers:
            try:
                d.quit()
            except Exception:
                pass
        return finish(procs, tmp)


if __name__ == "__main__":
    sys.exit(main())
