// The live view (docs/portal.md, "Live"): an EventSource on /live/<id>/events; each `frame` event
// holds the player's frames since the last event (joint points in metres, world axes,
// docs/conventions.md §6, each with its sensor time), the expert's newest and the gate. The
// player's frames wait in a small buffer and are drawn at their own times, kPlayoutDelayMs behind
// the newest, so batches that arrive together still move the avatar smoothly; the canvas is
// redrawn on each animation frame that has a newer pose to show. Needs body.js.
'use strict';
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

  const drawBody = (points, colour, within, width) => EmotionBody.draw(
      g, points, (s) => (within ? (within[s] ? '#2e7d32' : '#c62828') : colour), width);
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
