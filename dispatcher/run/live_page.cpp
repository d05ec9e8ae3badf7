// The live page served at / by --serve: self-contained (its script and style inline, no
// fonts), it reads /status a few times a second and the shown frame's preview when it changed.
#include "dispatcher/core/html.h"
#include "dispatcher/run/live_server.h"
#include "dispatcher/run/report_page.h"

namespace dispatcher {

namespace {

const char* const kLiveStyle = R"CSS(<style>
#bar{height:10px;background:#ddd;border-radius:5px;overflow:hidden;max-width:900px}
#fill{height:100%;width:0;background:#22c55e}
#summary{font-size:14px;margin:.4em 0}
.controls{font-size:13px;margin:.5em 0}.legend span{margin-right:1em;font-size:12px}
#view{position:relative;display:inline-block;background:#222;line-height:0}
#view img,#view canvas{display:block}#overlay{position:absolute;left:0;top:0}
#strip{display:flex;flex-wrap:wrap;gap:1px;max-width:900px;margin:.4em 0}
#strip i{display:block;width:9px;height:9px}
tr.pick{cursor:pointer}tr.shown td{background:#fff7d6}
</style>
)CSS";

const char* const kLiveBody = R"HTML(
<h1 id="title">rendering</h1>
<div class="sub" id="sub"></div>
<div id="bar"><div id="fill"></div></div>
<div id="summary">waiting for the master</div>
<div class="controls">colour the buckets by
 <label><input type="radio" name="by" value="state" checked> state</label>
 <label><input type="radio" name="by" value="rank"> rank</label>
 &middot; <label><input type="checkbox" id="grid" checked> grid over the image</label>
 &middot; <span id="showing"></span></div>
<div class="legend" id="legend"></div>
<div id="view"><canvas id="overlay"></canvas></div>
<div id="strip" title="every bucket of the frame, in the order they are handed out"></div>
<h2>Frames</h2>
<table id="frames"></table>
<h2>Ranks</h2>
<table id="ranks"></table>
<p id="live-check" data-updates="0" data-frames="0"></p>
)HTML";

const char* const kLiveScript = R"JS(<script>
var stateColours = {queued: '#8a8a8a', held: '#3b82f6', rendering: '#f59e0b', done: '#22c55e',
                    failed: '#ef4444', retried: '#a855f7'};
var live = null, shown = null, follow = true, shownSequence = -1, shownFrame = null;
var loading = false, updates = 0, frameLoads = 0, frameUrl = null;
function $(id) { return document.getElementById(id); }
function by() { return document.querySelector('input[name=by]:checked').value; }
function text(s) { var d = document.createElement('div'); d.textContent = s; return d.innerHTML; }
function duration(s) {
  if (s === null || s === undefined) return '\u2013';
  s = Math.round(s);
  var m = Math.floor(s / 60);
  return m ? m + ' min ' + (s % 60) + ' s' : s + ' s';
}
function rankColour(rank) {
  for (var i = 0; live && i < live.ranks.length; ++i)
    if (live.ranks[i].rank === rank) return live.ranks[i].colour;
  return '#555555';
}
function bucketColour(b) {
  if (by() === 'rank') return b.rank >= 0 ? rankColour(b.rank) : '#555555';
  return stateColours[b.state];
}
// The frame to show: the first one not finished (where the ranks are), or the last.
function currentFrame() {
  var f = live.frames;
  for (var i = 0; i < f.length; ++i) if (!f[i].written) return f[i].frame;
  return f.length ? f[f.length - 1].frame : 1;
}
function drawSummary() {
  var s = live, p = s.progress, j = s.job;
  var name = j.output.split('/').pop();
  document.title = name + ': ' + Math.floor(p.percent) + ' % (' + s.phase + ')';
  $('title').textContent = name;
  $('sub').textContent = j.scene + ' \u00b7 ' + j.engine + ' \u00b7 ' + j.width + '\u00d7' +
      j.height + ' \u00b7 ' + j.spp + ' spp \u00b7 ' + j.frames.length + ' frame(s) \u00b7 ' +
      j.bucket + ' buckets \u00b7 ' + j.mpi_ranks + ' MPI rank(s)';
  $('fill').style.width = p.percent.toFixed(1) + '%';
  $('fill').style.background = s.phase === 'failed' ? '#ef4444' : '#22c55e';
  var words = s.phase + ': ' + p.done + ' of ' + p.buckets + ' buckets (' +
      p.percent.toFixed(1) + ' %) \u00b7 elapsed ' + duration(s.elapsed_seconds) +
      ' \u00b7 ETA ' + duration(s.eta_seconds) + ' \u00b7 ' + p.buckets_per_second.toFixed(2) +
      ' buckets/s \u00b7 ' + p.failures + ' failure(s)';
  if (p.resumed) words += ' \u00b7 ' + p.resumed + ' from the journal';
  if (s.error) words += ' \u00b7 ' + s.error;
  $('summary').textContent = words;
}
function drawLegend() {
  var h = '';
  if (by() === 'state')
    for (var k in stateColours)
      h += '<span><span class="swatch" style="background:' + stateColours[k] + '"></span>' + k + '</span>';
  else
    for (var i = 0; i < live.ranks.length; ++i)
      h += '<span><span class="swatch" style="background:' + live.ranks[i].colour +
           '"></span>rank ' + live.ranks[i].rank + '</span>';
  $('legend').innerHTML = h;
}
function frameBuckets() {
  return live.buckets.filter(function (b) { return b.frame === shown; });
}
function drawGrid() {
  var j = live.job, c = $('overlay'), img = $('frame');
  var width = img ? img.clientWidth : Math.min(900, j.width);
  var scale = width / j.width;
  c.width = Math.round(j.width * scale);
  c.height = Math.round(j.height * scale);
  var g = c.getContext('2d');
  g.clearRect(0, 0, c.width, c.height);
  var strip = '', buckets = frameBuckets();
  for (var i = 0; i < buckets.length; ++i) {
    var b = buckets[i], colour = bucketColour(b), r = b.rect;
    strip += '<i style="background:' + colour + '" title="bucket ' + b.id + ': ' + b.state +
             (b.rank >= 0 ? ', rank ' + b.rank : '') + ', samples ' + b.samples[0] + '-' +
             b.samples[1] + '"></i>';
    if (!$('grid').checked) continue;
    var x = r[0] * scale, y = r[1] * scale, w = (r[2] - r[0]) * scale, h = (r[3] - r[1]) * scale;
    var finished = b.state === 'done' || b.state === 'retried';
    if (!finished || by() === 'rank') {
      g.globalAlpha = finished ? 0.25 : 0.45;
      g.fillStyle = colour;
      g.fillRect(x, y, w, h);
    }
    g.globalAlpha = 0.9;
    g.strokeStyle = colour;
    g.lineWidth = b.state === 'rendering' ? 2 : 1;
    g.strokeRect(x + 0.5, y + 0.5, w - 1, h - 1);
  }
  g.globalAlpha = 1;
  $('strip').innerHTML = strip;
}
function drawTables() {
  var h = '<tr><th>frame</th><th>buckets done</th><th>%</th><th>ETA</th><th class="l">state</th></tr>';
  live.frames.forEach(function (f) {
    h += '<tr class="pick' + (f.frame === shown ? ' shown' : '') + '" data-frame="' + f.frame +
         '"><td>' + f.frame + '</td><td>' + f.done + ' / ' + f.buckets + '</td><td>' +
         (f.buckets ? (100 * f.done / f.buckets).toFixed(0) : 100) + '</td><td>' +
         duration(f.eta_seconds) + '</td><td class="l">' +
         (f.written ? 'written' : f.done ? 'rendering' : 'waiting') + '</td></tr>';
  });
  $('frames').innerHTML = h;
  Array.prototype.forEach.call(document.querySelectorAll('#frames tr.pick'), function (row) {
    row.onclick = function () {
      var f = Number(row.getAttribute('data-frame'));
      follow = f === currentFrame();
      shown = f;
      redraw();
    };
  });
  h = '<tr><th>rank</th><th class="l">host</th><th class="l">state</th><th>buckets done</th>' +
      '<th>rate /s</th><th>busy</th><th>current bucket</th><th>held</th><th>failures</th>' +
      '<th class="l">why it left</th></tr>';
  live.ranks.forEach(function (r) {
    h += '<tr><td><span class="swatch" style="background:' + r.colour + '"></span>' + r.rank +
         '</td><td class="l">' + text(r.host || '\u2013') + '</td><td class="l' +
         (r.state === 'lost' || r.state === 'blocklisted' ? ' bad' : '') + '">' + r.state +
         '</td><td>' + r.buckets + '</td><td>' + r.rate.toFixed(2) + '</td><td>' +
         (100 * r.busy_share).toFixed(0) + ' %</td><td>' +
         (r.current === null ? '\u2013' : r.current) + '</td><td>' + r.held + '</td><td>' +
         r.failures + '</td><td class="l">' + text(r.reason) + '</td></tr>';
  });
  $('ranks').innerHTML = h;
}
function redraw() {
  if (!live) return;
  if (follow || shown === null) shown = currentFrame();
  $('showing').textContent = 'frame ' + shown + (follow ? ' (following the render)' : '');
  drawSummary();
  drawLegend();
  drawGrid();
  drawTables();
  loadFrame();
}
// The preview of the shown frame, fetched when it changed, swapped in once decoded.
function loadFrame() {
  if (loading || (shownSequence === live.sequence && shownFrame === shown)) return;
  loading = true;
  var sequence = live.sequence, frame = shown;
  fetch('frame.png?frame=' + frame + '&v=' + sequence, {cache: 'no-store'})
    .then(function (r) {
      if (!r.ok) throw new Error('frame ' + frame + ': HTTP ' + r.status);
      return r.blob();
    })
    .then(function (blob) {
      var url = URL.createObjectURL(blob), img = $('frame');
      if (!img) {
        img = document.createElement('img');
        img.id = 'frame';
        img.alt = 'the frame';
        img.style.width = Math.min(900, live.job.width) + 'px';
        $('view').insertBefore(img, $('overlay'));
      }
      img.onload = function () {
        if (frameUrl) URL.revokeObjectURL(frameUrl);
        frameUrl = url;
        shownSequence = sequence;
        shownFrame = frame;
        loading = false;
        $('live-check').setAttribute('data-frames', ++frameLoads);
        drawGrid();
        window.pageCheck();
        loadFrame();
      };
      img.onerror = function () {
        loading = false;
        pageErrors.push('the preview of frame ' + frame + ' did not decode');
        window.pageCheck();
      };
      img.src = url;
    })
    .catch(function (e) {
      loading = false;
      pageErrors.push(String(e.message || e));
      window.pageCheck();
    });
}
// A failed request is the master gone (the job ended): said, and tried again now and then. A
// failure of the page's own code is an error the page check counts.
function refresh() {
  fetch('status', {cache: 'no-store'})
    .then(function (r) {
      if (!r.ok) throw new Error('status: HTTP ' + r.status);
      return r.json();
    })
    .then(function (s) {
      live = s;
      try {
        redraw();
      } catch (e) {
        pageErrors.push('the page failed: ' + e.message);
      }
      $('live-check').setAttribute('data-updates', ++updates);
      $('live-check').setAttribute('data-phase', s.phase);
      window.pageCheck();
      if (s.phase !== 'done' && s.phase !== 'failed') setTimeout(refresh, 250);
    }, function (e) {
      $('summary').textContent = 'the master does not answer (the job ended, or stopped): ' +
          (e.message || e);
      setTimeout(refresh, 3000);
    });
}
document.querySelectorAll('input').forEach(function (i) { i.onchange = redraw; });
window.addEventListener('resize', function () { if (live) drawGrid(); });
refresh();
</script>
)JS";

}  // namespace

std::string live_page() {
  return std::string("<!DOCTYPE html>\n<html><head><meta charset=\"utf-8\">") +
         "<title>rendering</title>\n<link rel=\"icon\" href=\"data:,\">\n" + kPageCheckScript +
         kPageStyle + kLiveStyle + "</head><body>" + kLiveBody + kPageCheckElement + kLiveScript +
         "</body></html>\n";
}

}  // namespace dispatcher
