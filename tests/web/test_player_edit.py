"""The player's timeline is editable: double-click a segment, change its duration, and the page
regenerates only the changed tail (the gateway's `previous` edit), marks what was redone and
undoes it. Headless Chromium against the real embedded pipeline."""

from __future__ import annotations

from collections.abc import Iterator

import pytest

from tests.web.conftest import ServerThread
from tests.web.player import generate, open_player
from tests.web.test_player_gateway import blend_method, full_app

SHORT = "He walks to the fountain. He waves his right hand for three seconds. Then he runs to the bench. He bows."


@pytest.fixture(scope="module")
def server() -> Iterator[ServerThread]:
    with ServerThread(full_app()) as running:
        yield running


def roots(page, n: int) -> list:
    """The root position of frames 0..n-1 as the page holds them (one call)."""
    return page.evaluate(f"Array.from({{length: {n}}}, (_, k) => window.storymotion.frameRoot(k))")


def edit(page, index: int, seconds: float) -> dict:
    page.dblclick(f".tl-seg[data-index='{index}']")
    page.fill(".tl-edit", str(seconds))
    page.press(".tl-edit", "Enter")
    page.wait_for_function("window.storymotion.done && window.storymotion.lastEdit "
                           "&& window.storymotion.lastEdit.changedSegment !== null", timeout=120_000)
    return page.evaluate("window.storymotion.lastEdit")


def test_editing_a_segment_regenerates_only_the_tail_and_can_be_undone(page, server) -> None:
    open_player(page, server.url)
    state = generate(page, SHORT, timeout_ms=120_000, blend=blend_method("full"))
    assert state["done"] and state["lastError"] is None, state
    # the first edit of a story's result regenerates it from its plan (a story's hash covers no plan)
    first = edit(page, 1, 4.0)
    assert first["fromFrame"] == 0
    plan = page.evaluate("window.storymotion.plan")
    assert abs(plan["segments"][1]["end_s"] - plan["segments"][1]["start_s"] - 4.0) < 0.05
    nframes = page.evaluate("window.storymotion.nframes")
    before = roots(page, nframes)
    # then only the tail: the bow (segment 3) lasts longer
    second = edit(page, 3, 5.0)
    n = second["fromFrame"]
    assert second["changedSegment"] == 3 and n > 0 and second["framesSent"] < nframes
    after = roots(page, n)
    assert after == before[:n]  # the kept frames are the previous result's
    assert page.evaluate("window.storymotion.complete")
    redone = page.eval_on_selector_all(".tl-seg", "els => els.map(e => e.classList.contains('tl-redone'))")
    assert redone == [False, False, False, True]
    page.click("#undo-edit")
    assert page.evaluate("window.storymotion.nframes") == nframes
    assert page.evaluate(f"window.storymotion.frameRoot({nframes - 1})") == before[-1]
    assert page.evaluate("window.storymotion.undoDepth") == 1


def wait_edit(page) -> dict:
    page.wait_for_function("window.storymotion.done && window.storymotion.lastEdit "
                           "&& window.storymotion.lastEdit.changedSegment !== null", timeout=120_000)
    return page.evaluate("window.storymotion.lastEdit")


def kept_prefix(page, before: list, edit: dict) -> None:
    """Only the tail was redone: the frames before fromFrame are the previous result's."""
    n = edit["fromFrame"]
    assert n > 0 and edit["framesSent"] < page.evaluate("window.storymotion.nframes")
    assert roots(page, n) == before[:n]


def test_text_edge_and_map_edits_regenerate_only_the_tail(page, server) -> None:
    open_player(page, server.url)
    state = generate(page, SHORT, timeout_ms=120_000, blend=blend_method("full"))
    assert state["done"] and state["lastError"] is None, state
    edit(page, 1, 4.0)  # a story's first edit is a plan's result (in full); the next ones keep a prefix
    nframes = page.evaluate("window.storymotion.nframes")
    first = roots(page, nframes)

    # the bow's text: double-click, change the caption, Enter
    page.dblclick(".tl-seg[data-index='3']")
    page.fill(".tl-edit-text", "bow deeply")
    page.press(".tl-edit-text", "Enter")
    text_edit = wait_edit(page)
    assert text_edit["changedSegment"] == 3 and page.evaluate("window.storymotion.plan").get("segments")[3][
        "text"] == "bow deeply"
    kept_prefix(page, first, text_edit)
    redone = page.eval_on_selector_all(".tl-seg", "els => els.map(e => e.classList.contains('tl-redone'))")
    assert redone == [False, False, False, True]

    # the bow's right edge dragged to the right: a longer bow
    plan = page.evaluate("window.storymotion.plan")
    bow_s = plan["segments"][3]["end_s"] - plan["segments"][3]["start_s"]
    before = roots(page, page.evaluate("window.storymotion.nframes"))
    box = page.locator(".tl-seg[data-index='3'] .tl-handle").bounding_box()
    x, y = box["x"] + box["width"] / 2, box["y"] + box["height"] / 2
    page.mouse.move(x, y)
    page.mouse.down()
    page.mouse.move(x - 60, y, steps=4)  # the bow is the last block: its edge has room to the left
    page.mouse.up()
    edge_edit = wait_edit(page)
    plan = page.evaluate("window.storymotion.plan")
    assert edge_edit["changedSegment"] == 3
    assert plan["segments"][3]["end_s"] - plan["segments"][3]["start_s"] < bow_s - 0.3
    kept_prefix(page, before, edge_edit)

    # the run's end (the bench) dragged north on the map: the run goes to a target instead
    before = roots(page, page.evaluate("window.storymotion.nframes"))
    hx, hz = page.evaluate("window.storymotion.targetHandle(2)")
    page.mouse.move(hx, hz)
    page.mouse.down()
    page.mouse.move(hx, hz - 40, steps=4)
    page.mouse.up()
    map_edit = wait_edit(page)
    plan = page.evaluate("window.storymotion.plan")
    end = plan["segments"][2]["path"][-1]
    assert map_edit["changedSegment"] == 2 and end[1] < -0.8, end  # north of the bench at z = 0
    kept_prefix(page, before, map_edit)
    assert page.evaluate("window.storymotion.lastError") is None

    for _ in range(3):
        page.click("#undo-edit")
    assert page.evaluate("window.storymotion.undoDepth") == 1
    assert roots(page, nframes) == first
