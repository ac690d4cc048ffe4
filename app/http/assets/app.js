// The Ocellus status page: one MJPEG preview per camera, and the status polled once a second.
'use strict';

const POLL_MS = 1000;
let previewsBuilt = false;

function fmt(v) {
  if (typeof v === 'number') {
    return Number.isInteger(v) ? String(v) : v.toFixed(v < 10 ? 3 : 1);
  }
  return String(v);
}

function fillTable(table, rows) {
  const body = table.tBodies[0] || table;
  while (body.rows.length) {
    body.deleteRow(0);
  }
  for (const cells of rows) {
    const tr = body.insertRow();
    cells.forEach((c, i) => {
      const td = tr.insertCell();
      td.textContent = fmt(c);
      if (i > 0 && typeof c === 'number') {
        td.className = 'num';
      }
    });
  }
}

function buildPreviews(status) {
  const box = document.getElementById('previews');
  for (let i = 0; i < status.camera.cameras; ++i) {
    const fig = document.createElement('figure');
    const img = document.createElement('img');
    img.id = 'preview' + i;
    img.alt = 'camera ' + i;
    img.width = status.camera.width;
    img.height = status.camera.height;
    img.src = '/stream.mjpg?camera=' + i;
    const cap = document.createElement('figcaption');
    cap.textContent = 'camera ' + i + ' · ' + status.camera.width + '×' + status.camera.height + ' ' +
      status.camera.format;
    fig.append(img, cap);
    box.append(fig);
  }
  previewsBuilt = true;
}

function render(s) {
  if (!previewsBuilt) {
    buildPreviews(s);
  }
  document.getElementById('mode').textContent = s.mode;
  document.getElementById('camera-name').textContent = s.camera.name;
  document.getElementById('version').textContent = 'ocellus ' + s.version;
  const state = document.getElementById('state');
  state.textContent = 'live · ' + fmt(s.fps) + ' fps';
  state.className = 'state ok';
  fillTable(document.getElementById('pipeline'), [
    ['fps', s.fps],
    ['frames captured', s.frames.captured],
    ['frames processed', s.frames.processed],
    ['dropped (queue)', s.frames.dropped_queue],
    ['dropped (camera)', s.frames.dropped_camera],
    ['queue depth', s.frames.queue_depth],
    ['preview images', s.preview.encoded],
    ['preview lost (encoder / clients)', s.preview.dropped_encoder + ' / ' + s.preview.dropped_clients],
    ['MJPEG clients', s.preview.streams],
    ['uptime s', s.uptime_s],
  ]);
  fillTable(document.getElementById('stages'),
    Object.entries(s.stages).map(([name, st]) => [name, st.p50_ms, st.p99_ms, st.count]));
  const counters = [];
  for (const [group, values] of Object.entries(s.counters)) {
    for (const [name, v] of Object.entries(values)) {
      counters.push([group + ' ' + name, v]);
    }
  }
  fillTable(document.getElementById('counters'), counters);
  fillTable(document.getElementById('results'), Object.entries(s.results));
  const r = s.recording;
  document.getElementById('recording').textContent = r.active ?
    'recording into ' + r.dir + ': ' + r.frames_written + ' frames, ' + r.dropped + ' dropped' :
    (r.dir ? 'last: ' + r.dir + ' (' + r.frames_written + ' frames)' : 'not recording');
  document.getElementById('log').textContent = s.log.join('\n');
}

async function poll() {
  try {
    const response = await fetch('/api/status', {cache: 'no-store'});
    if (response.ok) {
      render(await response.json());
    } else {
      document.getElementById('state').textContent = 'status ' + response.status;
    }
  } catch (e) {
    const state = document.getElementById('state');
    state.textContent = 'disconnected';
    state.className = 'state';
  }
  setTimeout(poll, POLL_MS);
}

poll();
