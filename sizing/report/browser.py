"""Open a report in headless Chromium and check that every figure loads.

Used by the tests (and available to users): a copy of the report with a small
script appended is opened with ``chromium --headless --dump-dom``; on the
``load`` event the script records, for every ``<img>``, ``complete &&
naturalWidth > 0``, and writes the result as JSON into a ``<pre>`` element that
the dumped DOM carries back. The report itself contains no script.

Chromium runs isolated: a throw-away profile, no sandbox (containers run as
root), no GPU, no network services (``--disable-background-networking`` and
friends). Debian packages: ``chromium``, ``chromium-driver``.
"""

from __future__ import annotations

import json
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

CHROMIUM_NAMES = ("chromium", "chromium-browser", "google-chrome", "google-chrome-stable")
CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--disable-dev-shm-usage", "--virtual-time-budget=10000")
RESULT_ID = "sizing-browser-check"

_PROBE = """<script>
window.addEventListener('load', function () {
  var imgs = Array.prototype.slice.call(document.images);
  var out = {title: document.title, n_tables: document.getElementsByTagName('table').length,
             n_headings: document.querySelectorAll('h1,h2,h3').length,
             images: imgs.map(function (i) {
               return {alt: i.alt, complete: i.complete, naturalWidth: i.naturalWidth,
                       naturalHeight: i.naturalHeight, ok: i.complete && i.naturalWidth > 0};
             })};
  var pre = document.createElement('pre');
  pre.id = '%s';
  pre.textContent = JSON.stringify(out);
  document.body.appendChild(pre);
});
</script>""" % RESULT_ID


def find_chromium():
    """Path of a Chromium (or Chrome) executable, or None."""
    for name in CHROMIUM_NAMES:
        path = shutil.which(name)
        if path:
            return path
    return None


def browser_check(html_path, chromium=None, timeout=90):
    """Load a report in headless Chromium; return what the page saw.

    Parameters
    ----------
    html_path : path-like
        The report (left untouched; a probed copy is opened).
    chromium : str or None
        Executable (default :func:`find_chromium`).
    timeout : float
        Seconds before giving up [s].

    Returns
    -------
    dict
        ``title``, ``n_tables``, ``n_headings``, ``images`` (list of dicts with
        ``alt``, ``complete``, ``naturalWidth``, ``naturalHeight``, ``ok``) and
        ``all_images_ok``.

    Raises
    ------
    RuntimeError
        No Chromium found, or its output carried no result.
    """
    chromium = chromium or find_chromium()
    if not chromium:
        raise RuntimeError("no chromium executable found (install the Debian package 'chromium')")
    text = Path(html_path).read_text(encoding="utf-8")
    if "</body>" not in text:
        raise RuntimeError(f"{html_path}: no </body>")
    with tempfile.TemporaryDirectory(prefix="sizing-chromium-") as tmp:
        probe = Path(tmp) / "probe.html"
        probe.write_text(text.replace("</body>", _PROBE + "\n</body>", 1), encoding="utf-8")
        cmd = [chromium, *CHROMIUM_FLAGS, f"--user-data-dir={Path(tmp) / 'profile'}",
               "--dump-dom", probe.as_uri()]
        proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    match = re.search(rf'<pre id="{RESULT_ID}">(.*?)</pre>', proc.stdout, re.S)
    if not match:
        raise RuntimeError(f"chromium returned no result (exit {proc.returncode}): "
                           f"{proc.stderr.strip()[-500:]}")
    import html as _html
    result = json.loads(_html.unescape(match.group(1)))
    result["all_images_ok"] = bool(result["images"]) and all(i["ok"] for i in result["images"])
    return result
