"""ddtp.browse without a browser: the retry of a page whose data has not arrived yet."""

from ddtp.browse import Chromium


def fake(doms):
    browser = Chromium.__new__(Chromium)  # no chromium needed
    calls = []

    def run(url, flags, wait_ms, timeout, done):
        calls.append(wait_ms)
        return doms[len(calls) - 1]

    browser._run = run
    return browser, calls


def test_a_page_without_its_data_is_loaded_again_with_twice_the_wait():
    browser, calls = fake(["<html>empty</html>", "<html>empty</html>", "<html>>sysid<</html>", "never"])
    dom = browser.dom("http://x", wait_ms=5000, until=lambda d: ">sysid<" in d)
    assert dom == "<html>>sysid<</html>" and calls == [5000, 10000, 20000]


def test_the_last_dom_comes_back_when_the_data_never_arrives():
    browser, calls = fake(["<html>a</html>", "<html>b</html>"])
    assert browser.dom("http://x", wait_ms=100, until=lambda d: False, tries=2) == "<html>b</html>"
    assert calls == [100, 200]


def test_without_until_one_load():
    browser, calls = fake(["<html>a</html>", "<html>b</html>"])
    assert browser.dom("http://x", wait_ms=100) == "<html>a</html>" and calls == [100]
