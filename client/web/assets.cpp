#include "assets.h"

#include "emotion/client/report.h"

namespace emotion::web {

const std::string& PortalCss() {
  static const std::string css = client::ReportCss() + R"css(
body{margin:0;max-width:none;background:#fff}
header.top{display:flex;align-items:center;gap:20px;padding:10px 24px;background:#17324d;color:#fff}
header.top a,header.top button{color:#fff;font-size:14px}
header.top .brand{font-weight:bold;font-size:17px;text-decoration:none}
header.top nav{display:flex;gap:16px;flex:1}
header.top form{margin:0}
header.top button{background:none;border:1px solid #fff;border-radius:4px;padding:3px 10px;cursor:pointer}
main{max-width:960px;margin:20px auto;padding:0 24px}
a{color:#0b5cad}
label{display:block;margin:10px 0 4px;font-weight:bold;font-size:14px}
input,select{font-size:15px;padding:5px 8px;border:1px solid #767676;border-radius:4px}
button.primary,input[type=submit]{background:#0b5cad;color:#fff;border:0;border-radius:4px;padding:7px 16px;font-size:15px;cursor:pointer;margin-top:12px}
.error{background:#fdecea;color:#8a1c14;border:1px solid #e0b4b0;padding:10px 14px;border-radius:6px}
.notice{background:#e8f3e8;color:#1d5b1d;border:1px solid #b5d6b5;padding:10px 14px;border-radius:6px}
table.list{width:100%}table.list td,table.list th{text-align:left}
.muted{color:#595959}
form.inline{display:inline}
.row{display:flex;gap:28px;flex-wrap:wrap}
.row>section{flex:1;min-width:280px}
svg.spark{width:120px;height:28px}
#progress svg.chart{max-width:640px}
#live-canvas{width:100%;max-width:720px;height:auto;background:#f5f7fa;border-radius:8px;display:block}
.gate-list{list-style:none;padding:0;margin:0;font-size:14px}
.gate-list li.off{color:#8a1c14;font-weight:bold}
.hold{height:10px;background:#e4e8ee;border-radius:5px;overflow:hidden;max-width:300px}
.hold>div{height:100%;width:0;background:#2e7d32}
.live-grid{display:flex;gap:24px;flex-wrap:wrap}
.live-grid>div{flex:1;min-width:260px}
)css";
  return css;
}

// The live view (docs/portal.md, "Live"): an EventSource on /live/<id>/events; each `frame` event
// holds the player's frames since the last event (joint points in metres, world axes,
// docs/conventions.md §6, each with its sensor time), the expert's newest and the gate. The
// player's frames wait in a small buffer and are drawn at their own times, kPlayoutDelayMs behind
// the newest, so batches that arrive together still move the avatar smoothly; the canvas is
// redrawn on each animation frame that has a newer pose to show.
const std::string& LiveScript() {
  static const std::string js = R"js('use strict';
(function () {
  const root = document.getElementById('live');
  if (!root) return;
  const canvas = document.getElementById('live-canvas');
  const g = canvas.getContext('2d');
  const text = (id, value) => { const el = document.getElementById(id); if (el) el.textContent = value; };
  const names = JSON.parse(root.dataset.segments);
  const titles = JSON.parse(root.dataset.milestones);
  let player = null, expert = null, gate = null, dirty = false, frames = 0, received = 0;
  const kPlayoutDelayMs = 150;
  const queue = [];     // player frames not yet shown, oldest first
  let offset = null;    // performance.now() - sensor time in ms, with the delay
  const resync = (t) => { offset = performance.now() - t * 1000 + kPlayoutDelayMs; };
  let windowStart = performance.now(), windowFrames = 0;

  // Two views side by side: from the front (the player's left on the right) and from their right
  // side (forward to the right), so a forward fold shows as well as a raised arm.
  function project(p, view) {
    const w = canvas.width, h = canvas.height, scale = h / 2.4;
    const cx = view === 0 ? w / 4 : (3 * w) / 4;
    return [cx + (view === 0 ? p[1] : p[0]) * scale, h - 0.08 * h - p[2] * scale];
  }
  function drawBody(points, colour, within, width) {
    if (!points) return;
    for (let view = 0; view < 2; view++) {
      for (let s = 0; s < 10; s++) {
        const a = project(points[2 * s], view), b = project(points[2 * s + 1], view);
        g.strokeStyle = within ? (within[s] ? '#2e7d32' : '#c62828') : colour;
        g.lineWidth = width;
        g.lineCap = 'round';
        g.beginPath(); g.moveTo(a[0], a[1]); g.lineTo(b[0], b[1]); g.stroke();
      }
    }
  }
  function draw() {
    if (offset !== null && queue.length) {
      const target = (performance.now() - offset) / 1000;
      // Far behind (a stall) or far ahead (a restarted stream): start again from the newest.
      if (queue[queue.length - 1].t - target > 1 || target - queue[0].t > 1) resync(queue[queue.length - 1].t);
      let next = null;
      while (queue.length && queue[0].t <= (performance.now() - offset) / 1000) next = queue.shift();
      if (next) { player = next.p; dirty = true; }
    }
    if (dirty) {
      dirty = false;
      frames++;
      g.clearRect(0, 0, canvas.width, canvas.height);
      g.globalAlpha = 0.45;
      drawBody(expert, '#3b7dd8', null, 10);
      g.globalAlpha = 1;
      drawBody(player, '#d9534f', gate && gate.waiting ? gate.within : null, 6);
      canvas.dataset.drawn = String(frames);
      windowFrames++;
    }
    const now = performance.now();
    if (now - windowStart >= 1000) {
      text('live-rate', windowFrames ? (1000 * windowFrames / (now - windowStart)).toFixed(0) + ' frames a second' : '');
      windowStart = now;
      windowFrames = 0;
    }
    requestAnimationFrame(draw);
  }
  requestAnimationFrame(draw);

  function showGate() {
    if (!gate) return;
    const list = document.getElementById('gate-list');
    list.textContent = '';
    const order = gate.error.map((e, i) => i).sort((a, b) => gate.error[b] - gate.error[a]);
    for (const i of order) {
      const li = document.createElement('li');
      li.textContent = names[i] + ': ' + gate.error[i].toFixed(0) + '\u00b0' + (gate.within[i] ? '' : ' (off)');
      if (!gate.within[i]) li.className = 'off';
      list.appendChild(li);
    }
    const off = order.filter((i) => !gate.within[i]).slice(0, 3).map((i) => names[i]);
    text('gate-worst', gate.waiting ? (off.length ? 'Furthest off: ' + off.join(', ') : 'All segments within ' + gate.tolerance.toFixed(0) + '\u00b0') : 'The expert is moving');
    text('hold-time', gate.held.toFixed(1) + ' s');
    document.getElementById('hold-bar').style.width = Math.round(100 * Math.min(1, gate.progress)) + '%';
    if (gate.hint) text('hint', gate.hint);
  }

  const source = new EventSource(root.dataset.events);
  source.addEventListener('frame', (e) => {
    const f = JSON.parse(e.data);
    if (f.players) {
      for (const p of f.players) queue.push(p);
      if (offset === null) resync(f.players[f.players.length - 1].t);
      if (queue.length > 500) queue.splice(0, queue.length - 500);
    }
    if (f.expert) expert = f.expert;
    if (f.gate) gate = f.gate; else if (gate) gate.waiting = false;
    received++;
    root.dataset.frames = String(received);
    text('session-time', f.t.toFixed(1) + ' s');
    dirty = true;
    showGate();
  });
  source.addEventListener('milestone', (e) => {
    const m = JSON.parse(e.data);
    if (m.kind === 'completed') {
      text('milestones-done', String(m.number));
      root.dataset.completed = String(m.number);
    }
    if (m.kind === 'reached') text('milestone-name', m.number + '. ' + (titles[m.number - 1] || ''));
    if (m.kind === 'assist' && m.hint) text('hint', m.hint);
    if (m.kind === 'finished') text('live-state', 'finished');
  });
  source.addEventListener('session', (e) => {
    const s = JSON.parse(e.data);
    text('live-state', s.state);
    text('milestones-done', String(s.milestones_completed));
    root.dataset.completed = String(s.milestones_completed);
  });
  source.addEventListener('feedback', (e) => {
    const fb = JSON.parse(e.data);
    text('live-state', 'finished: score ' + fb.score.toFixed(0));
    const link = document.getElementById('report-link');
    if (link) link.hidden = false;
  });
  source.addEventListener('end', (e) => {
    text('live-note', JSON.parse(e.data).message);
    source.close();
  });

  for (const form of document.querySelectorAll('form.reset-form')) {
    form.addEventListener('submit', (e) => {
      e.preventDefault();
      fetch(form.action, { method: 'POST', body: new URLSearchParams(new FormData(form)),
                           credentials: 'same-origin', headers: { 'X-Requested-With': 'fetch' } })
        .then((r) => r.text().then((t) => text('reset-status', t)))
        .catch(() => text('reset-status', 'The request did not reach the portal.'));
    });
  }
})();
)js";
  return js;
}

}  // namespace emotion::web
