// The routine editor (docs/portal.md, "The routine editor"): the take's timeline (the body's
// speed, its holds shaded, the start and each milestone marked) with the body drawn at the cursor
// from the front and the side (body.js), over the form the server reads. A mark dragged on the
// timeline, "Move to the cursor" or a time typed into the form moves a milestone; the rows stay in
// time order and their fields numbered m0_, m1_, ... as the server expects. Needs body.js.
'use strict';
(function () {
  const root = document.getElementById('editor');
  if (!root) return;
  const body = document.getElementById('editor-body');
  const line = document.getElementById('timeline');
  const cursor = document.getElementById('cursor');
  const cursorText = document.getElementById('cursor-time');
  const list = document.getElementById('milestones');
  const template = document.getElementById('milestone-template');
  const start = document.getElementById('start_s');
  const bg = body.getContext('2d'), lg = line.getContext('2d');
  let data = null;
  let drag = null;  // the time input of the mark being dragged
  const kUnworn = '#9e9e9e', kBody = '#17324d', kMark = '#0b5cad', kStart = '#2e7d32', kCursor = '#c62828';

  const rows = () => Array.from(list.querySelectorAll('fieldset.milestone'));
  const timeOf = (input) => parseFloat(input.value);
  const span = () => [data.times[0], data.times[data.times.length - 1]];
  const xOf = (t) => { const [a, b] = span(); return ((t - a) / Math.max(b - a, 1e-9)) * line.width; };
  const tOf = (x) => { const [a, b] = span(); return a + (x / line.width) * (b - a); };

  // The frame of the thinned timeline nearest t.
  function frameAt(t) {
    let lo = 0, hi = data.times.length - 1;
    while (hi - lo > 1) { const mid = (lo + hi) >> 1; if (data.times[mid] < t) lo = mid; else hi = mid; }
    return Math.abs(data.times[lo] - t) <= Math.abs(data.times[hi] - t) ? lo : hi;
  }

  function drawBody() {
    const i = frameAt(parseFloat(cursor.value));
    const flat = data.points[i], points = [];
    for (let p = 0; p < 20; p++) points.push([flat[3 * p] / 1000, flat[3 * p + 1] / 1000, flat[3 * p + 2] / 1000]);
    bg.clearRect(0, 0, body.width, body.height);
    EmotionBody.draw(bg, points, (s) => (data.worn[s] ? kBody : kUnworn), 7);
    body.dataset.frame = String(i);
  }

  function drawTimeline() {
    const w = line.width, h = line.height;
    lg.clearRect(0, 0, w, h);
    lg.fillStyle = '#e8f3e8';
    for (const [a, b] of data.holds) lg.fillRect(xOf(a), 0, Math.max(1, xOf(b) - xOf(a)), h);
    lg.strokeStyle = '#767676';
    lg.lineWidth = 1;
    lg.beginPath();
    data.speeds.forEach((v, i) => {
      const x = xOf(data.times[i]), y = h - 4 - Math.min(v, 200) / 200 * (h - 24);
      if (i === 0) lg.moveTo(x, y); else lg.lineTo(x, y);
    });
    lg.stroke();
    const mark = (t, colour, label) => {
      const x = xOf(t);
      lg.strokeStyle = colour; lg.fillStyle = colour; lg.lineWidth = 2;
      lg.beginPath(); lg.moveTo(x, 14); lg.lineTo(x, h); lg.stroke();
      lg.font = '11px sans-serif'; lg.textAlign = 'center'; lg.fillText(label, x, 11);
    };
    if (!isNaN(timeOf(start))) mark(timeOf(start), kStart, 'S');
    rows().forEach((r, k) => { const t = timeOf(r.querySelector('input.at')); if (!isNaN(t)) mark(t, kMark, String(k + 1)); });
    const x = xOf(parseFloat(cursor.value));
    lg.strokeStyle = kCursor; lg.lineWidth = 1;
    lg.beginPath(); lg.moveTo(x, 0); lg.lineTo(x, h); lg.stroke();
    line.dataset.marks = String(rows().length);
  }

  function setCursor(t) {
    const [a, b] = span();
    cursor.value = String(Math.min(b, Math.max(a, t)));
    cursorText.textContent = parseFloat(cursor.value).toFixed(2) + ' s';
    drawBody();
    drawTimeline();
  }

  // The rows in time order, numbered, their fields named m<k>_... and labelled to match.
  function renumber() {
    const sorted = rows().sort((a, b) => (timeOf(a.querySelector('input.at')) || 0) - (timeOf(b.querySelector('input.at')) || 0));
    sorted.forEach((r, k) => {
      list.appendChild(r);
      r.querySelector('.number').textContent = String(k + 1);
      for (const input of r.querySelectorAll('input')) {
        input.name = 'm' + k + '_' + input.classList[0];  // its class is the field's name
        if (input.type !== 'hidden') {
          const label = input.parentElement.querySelector('label');
          input.id = input.name;
          label.htmlFor = input.name;
        }
      }
    });
    drawTimeline();
  }

  function wire(row) {
    row.querySelector('.remove').addEventListener('click', () => { row.remove(); renumber(); });
    row.querySelector('.to-cursor').addEventListener('click', () => {
      row.querySelector('input.at').value = parseFloat(cursor.value).toFixed(2);
      renumber();
    });
    const at = row.querySelector('input.at');
    at.addEventListener('change', renumber);
    at.addEventListener('focus', () => { if (!isNaN(timeOf(at))) setCursor(timeOf(at)); });
  }

  document.getElementById('add-milestone').addEventListener('click', () => {
    const row = template.content.firstElementChild.cloneNode(true);
    const n = rows().length + 1;
    row.querySelector('input.at').value = parseFloat(cursor.value).toFixed(2);
    row.querySelector('input.id').value = 'pose-' + n;
    row.querySelector('input.title').value = 'Pose ' + n;
    list.appendChild(row);
    wire(row);
    renumber();
  });
  document.getElementById('start-here').addEventListener('click', () => {
    start.value = parseFloat(cursor.value).toFixed(2);
    drawTimeline();
  });
  start.addEventListener('change', drawTimeline);
  cursor.addEventListener('input', () => setCursor(parseFloat(cursor.value)));

  // On the timeline: press near a mark and drag it; press elsewhere to move the cursor.
  const eventX = (e) => (e.clientX - line.getBoundingClientRect().left) * (line.width / line.getBoundingClientRect().width);
  line.addEventListener('pointerdown', (e) => {
    if (!data) return;
    const x = eventX(e);
    const inputs = [start].concat(rows().map((r) => r.querySelector('input.at')));
    let best = null, bestDx = 8;
    for (const input of inputs) {
      const dx = Math.abs(xOf(timeOf(input)) - x);
      if (dx < bestDx) { best = input; bestDx = dx; }
    }
    drag = best;
    if (drag) line.setPointerCapture(e.pointerId);
    setCursor(tOf(x));
  });
  line.addEventListener('pointermove', (e) => {
    if (!drag) return;
    const t = tOf(eventX(e));
    drag.value = Math.min(span()[1], Math.max(span()[0], t)).toFixed(2);
    setCursor(t);
  });
  const drop = () => { if (drag) { drag = null; renumber(); } };
  line.addEventListener('pointerup', drop);
  line.addEventListener('pointercancel', drop);

  rows().forEach(wire);
  const params = new URLSearchParams();
  for (const name of ['still', 'min_hold']) {
    const field = document.querySelector('#routine-form input[name=' + name + ']');
    if (field && field.value) params.set(name, field.value);
  }
  fetch(root.dataset.timeline + '?' + params.toString(), { credentials: 'same-origin' })
    .then((r) => { if (!r.ok) throw new Error(r.status); return r.json(); })
    .then((d) => {
      data = d;
      root.dataset.frames = String(d.times.length);
      setCursor(rows().length ? timeOf(rows()[0].querySelector('input.at')) : d.times[0]);
    })
    .catch(() => { root.dataset.failed = 'true'; cursorText.textContent = 'The take did not load.'; });
})();
