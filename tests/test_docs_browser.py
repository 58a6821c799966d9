"""The built documentation as a reader sees it: headless Chromium, no network.

Every page with math must show it typeset by MathJax (no raw ``\\(`` or ``\\[`` left in the
visible text), every tutorial's figures must load, and no page may fetch anything from outside
the built site. The check needs a built site and Chromium, so it runs only when
``PRORL_DOCS_HTML`` names the site, and then fails if either is missing::

    sphinx-build -W -b html docs docs/_build/html
    PRORL_DOCS_HTML=docs/_build/html python -m pytest tests/test_docs_browser.py

``.ci/run`` does exactly that. Chromium is driven over its DevTools pipe
(``--remote-debugging-pipe``: JSON messages on file descriptors 3 and 4), so one browser opens
every page and no client library is needed.
"""
from __future__ import annotations

import json
import os
import re
import select
import shutil
import subprocess
from pathlib import Path

import pytest

SITE = os.environ.get("PRORL_DOCS_HTML")
pytestmark = pytest.mark.skipif(not SITE, reason="set PRORL_DOCS_HTML to a built site")

# flags that run as root in a container, with nothing reaching the network
FLAGS = (
    "--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
    "--disable-background-networking", "--disable-component-update", "--disable-sync",
    "--host-resolver-rules=MAP * ~NOTFOUND",
)
TIMEOUT_S = 30.0
# a script, stylesheet, image or font that a page would fetch from the network
EXTERNAL = re.compile(r'<(?:script|link|img)\b[^>]*\b(?:src|href)="((?:https?:)?//[^"]+)"')

# Resolves once MathJax has typeset the page and every image has loaded or failed.
INSPECT = """(async () => {
  if (window.MathJax && MathJax.startup) await MathJax.startup.promise;
  const images = [...document.images];
  images.forEach(img => { img.loading = "eager"; });
  await Promise.all(images.map(img => img.complete ? null
    : new Promise(done => { img.onload = img.onerror = done; })));
  return {
    math: document.querySelectorAll(".math").length,
    unrendered: [...document.querySelectorAll(".math")]
      .filter(el => !el.querySelector("mjx-container")).map(el => el.textContent),
    text: document.body.innerText,
    images: images.map(img => [img.currentSrc || img.src, img.naturalWidth]),
  };
})()"""


class Chromium:
    """A headless Chromium with one tab, driven by DevTools protocol calls over a pipe."""

    def __init__(self, binary: str, profile: Path) -> None:
        to_browser, self._out = os.pipe()
        self._in, from_browser = os.pipe()

        def on_fds_3_and_4():  # where --remote-debugging-pipe reads and writes
            # safe in this order: from_browser, opened after to_browser, is never fd 3
            os.dup2(to_browser, 3)
            os.dup2(from_browser, 4)

        self.process = subprocess.Popen(
            [binary, *FLAGS, f"--user-data-dir={profile}", "--remote-debugging-pipe"],
            stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL,
            preexec_fn=on_fds_3_and_4, pass_fds=(3, 4),
        )
        os.close(to_browser)
        os.close(from_browser)
        self._buffer, self._events, self._next_id = b"", [], 0
        try:
            target = self.call("Target.createTarget", url="about:blank")["targetId"]
            self.session = self.call("Target.attachToTarget", targetId=target, flatten=True)[
                "sessionId"
            ]
            self.call("Page.enable", sessionId=self.session)
        except BaseException:
            self._stop()
            raise

    def _receive(self) -> dict:
        while b"\0" not in self._buffer:
            if not select.select([self._in], [], [], TIMEOUT_S)[0]:
                raise TimeoutError(f"Chromium sent nothing for {TIMEOUT_S} s")
            chunk = os.read(self._in, 1 << 16)
            if not chunk:
                raise ConnectionError("Chromium closed its DevTools pipe")
            self._buffer += chunk
        message, self._buffer = self._buffer.split(b"\0", 1)
        return json.loads(message)

    def call(self, method: str, sessionId: str | None = None, **params) -> dict:
        self._next_id += 1
        message = {"id": self._next_id, "method": method, "params": params}
        if sessionId:
            message["sessionId"] = sessionId
        os.write(self._out, json.dumps(message).encode() + b"\0")
        while True:
            reply = self._receive()
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise RuntimeError(f"{method}: {reply['error']}")
                return reply["result"]
            self._events.append(reply.get("method"))

    def open(self, page: Path) -> dict:
        """Loads ``page`` and returns what :data:`INSPECT` reports of it."""
        self._events.clear()
        result = self.call("Page.navigate", sessionId=self.session, url=page.as_uri())
        assert "errorText" not in result, f"{page}: {result['errorText']}"
        while "Page.loadEventFired" not in self._events:
            self._events.append(self._receive().get("method"))
        value = self.call(
            "Runtime.evaluate", sessionId=self.session, expression=INSPECT,
            awaitPromise=True, returnByValue=True,
        )
        assert "exceptionDetails" not in value, f"{page}: {value['exceptionDetails']}"
        return value["result"]["value"]

    def close(self) -> None:
        """Asks Chromium to quit; kills it if it has not within 10 s."""
        try:
            self.call("Browser.close")
            self.process.wait(timeout=10)
        finally:
            self._stop()

    def _stop(self) -> None:
        if self.process.poll() is None:
            self.process.kill()
            self.process.wait()
        os.close(self._in)
        os.close(self._out)


@pytest.fixture(scope="module")
def site() -> Path:
    root = Path(SITE).resolve()
    if not (root / "index.html").is_file():
        pytest.fail(f"PRORL_DOCS_HTML={SITE} holds no built site (no index.html)")
    return root


@pytest.fixture(scope="module")
def pages(site, tmp_path_factory) -> dict[str, dict]:
    """What the browser shows of every page with math or images."""
    binary = shutil.which("chromium") or shutil.which("chromium-browser")
    if binary is None:
        pytest.fail("no chromium on PATH (Debian: apt-get install chromium)")
    paths = [
        page for page in sorted(site.rglob("*.html"))
        if any(mark in page.read_text("utf-8") for mark in ('class="math', "<img "))
    ]
    browser = Chromium(binary, tmp_path_factory.mktemp("chromium-profile"))
    try:
        return {p.relative_to(site).as_posix(): browser.open(p) for p in paths}
    finally:
        browser.close()


def test_math_pages_are_found(pages):
    with_math = {name for name, page in pages.items() if page["math"]}
    assert {"index.html", "concepts.html"} <= with_math


def test_every_equation_is_typeset(pages):
    for name, page in pages.items():
        assert not page["unrendered"], f"{name}: raw math {page['unrendered'][:3]}"
        for delimiter in ("\\(", "\\["):
            assert delimiter not in page["text"], f"{name} shows raw {delimiter} in its text"


def test_tutorial_figures_load(pages):
    tutorials = {n: p for n, p in pages.items() if n.startswith("auto_tutorials/tutorial_")}
    assert len(tutorials) >= 4
    for name, page in tutorials.items():
        assert page["images"], f"{name} has no figure"
    for name, page in pages.items():
        broken = [src for src, width in page["images"] if width == 0]
        assert not broken, f"{name}: images that did not load: {broken}"


def test_no_page_loads_anything_from_outside_the_site(site):
    for page in site.rglob("*.html"):
        remote = EXTERNAL.findall(page.read_text("utf-8"))
        assert not remote, f"{page.relative_to(site)} loads {remote}"
