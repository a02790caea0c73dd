"""The HFB-320 report opened in headless Chromium: no console errors, every figure drawn.

The page itself has no scripts; its figures are inline SVG. For the check a copy gets a
small probe script: at the top of <head> it records ``window.onerror`` and
``console.error`` calls, and after ``load`` it writes into the DOM, for every figure, its
rendered size, the size its SVG asks for, how many of its texts the browser laid out with
a width and how many of its paths and rectangles have an extent, which
``chromium --headless --dump-dom`` prints. The original page is also loaded with
Chromium's console logging on, and a screenshot is taken of it.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess

import pytest

from aerosid.cli import main
from conftest import ROOT, shared_file

pytestmark = pytest.mark.browser

PROBE_HEAD = """<script>window.__errors=[];
window.addEventListener('error',function(e){window.__errors.push(String(e.message||e))},true);
(function(){var c=console.error;console.error=function(){
window.__errors.push(Array.prototype.join.call(arguments,' '));c.apply(console,arguments)}})();
</script>"""
PROBE_BODY = """<script>window.addEventListener('load',function(){
var f=[].slice.call(document.querySelectorAll('figure > svg')).map(function(s){
var r=s.getBoundingClientRect(),t=[].slice.call(s.querySelectorAll('text'));
var marks=[].slice.call(s.querySelectorAll('path,rect')).map(function(p){
var b=p.getBBox();return b.width+b.height});
return {id:s.parentNode.id,vw:s.viewBox.baseVal.width,vh:s.viewBox.baseVal.height,
w:r.width,h:r.height,texts:t.length,
laid:t.filter(function(e){return e.getComputedTextLength()>0}).length,
drawn:marks.filter(function(a){return a>0}).length}});
var p=document.createElement('pre');p.id='aerosid-probe';
p.textContent=JSON.stringify({figures:f,errors:window.__errors});
document.body.appendChild(p)});</script>"""


def _chromium() -> str:
    exe = shutil.which("chromium") or shutil.which("chromium-browser")
    if exe is None:
        pytest.skip("chromium is not on PATH (install Debian's 'chromium' to run browser tests)")
    return exe


def _run(exe, *args, timeout=90):
    return subprocess.run([exe, "--headless", "--no-sandbox", "--disable-gpu",
                           "--disable-dev-shm-usage", "--hide-scrollbars", *args],
                          capture_output=True, text=True, timeout=timeout)


@pytest.fixture(scope="module")
def report(tmp_path_factory):
    exe = _chromium()
    shared_file("fvsysid/hfb320_1_10.asc")
    out = tmp_path_factory.mktemp("browser")
    assert main(["run", str(ROOT / "examples/hfb320_output_error.toml"), "--quiet",
                 "--output", str(out)]) == 0
    return exe, out / "report.html"


def test_report_renders_every_figure_without_console_errors(report, tmp_path):
    exe, page = report
    html = page.read_text(encoding="utf-8")
    probe = tmp_path / "probe.html"
    probe.write_text(html.replace("<head>", "<head>" + PROBE_HEAD, 1)
                     .replace("</body>", PROBE_BODY + "</body>", 1), encoding="utf-8")
    res = _run(exe, "--virtual-time-budget=10000", "--dump-dom", probe.as_uri())
    m = re.search(r'<pre id="aerosid-probe">(.*?)</pre>', res.stdout, re.S)
    assert m, f"probe output missing; chromium stderr: {res.stderr[-2000:]}"
    found = json.loads(m.group(1).replace("&quot;", '"').replace("&amp;", "&"))
    assert found["errors"] == []
    figs = found["figures"]
    assert len(figs) == html.count("<figure ") >= 7
    for f in figs:
        assert f["vw"] > 0 and f["vh"] > 0, f
        # shown at its own aspect ratio (scaled down only to fit the page)
        assert f["w"] > 0 and f["h"] / f["w"] == pytest.approx(f["vh"] / f["vw"], rel=0.02), f
        assert f["texts"] > 5 and f["laid"] == f["texts"], f     # every label set in a font
        assert f["drawn"] >= 3, f     # background, a panel and what is drawn in it
    # the untouched page: Chromium's own console log has no errors
    log = _run(exe, "--enable-logging=stderr", "--v=0", "--virtual-time-budget=5000",
               "--dump-dom", page.as_uri())
    console = [ln for ln in log.stderr.splitlines() if "CONSOLE" in ln]
    assert not [ln for ln in console if "rror" in ln or "Uncaught" in ln], console


def test_report_screenshot(report, tmp_path):
    exe, page = report
    shot = tmp_path / "report.png"
    res = _run(exe, f"--screenshot={shot}", "--window-size=1100,1500", page.as_uri())
    assert shot.is_file(), res.stderr[-2000:]
    from PIL import Image

    with Image.open(shot) as im:
        assert im.size == (1100, 1500)
        assert len(im.convert("L").getcolors(1 << 16) or []) > 10  # not a blank page
