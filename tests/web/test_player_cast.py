"""The web player plays a story with several characters from the real gateway and pipeline:
every character arrives whole, each has a labelled timeline row with its segments, and the
first is played as any story is while the others are drawn beside it in the same body (a
screenshot in test-artifacts/web/)."""

from __future__ import annotations

import math

from tests.web.player import generate, open_player
from tests.web.test_player_gateway import blend_method, servers  # noqa: F401 - the module's server fixture

STORY = "Anna walks to the bench. Ben runs to the fountain and waves."


def test_every_character_is_shown_labelled_with_a_timeline_row(page, servers, artifacts_dir) -> None:  # noqa: F811
    server = servers("full")
    open_player(page, server.url)
    state = generate(page, STORY, "park", timeout_ms=240_000, blend=blend_method("full"))
    assert state["status"] == "done", state["lastError"]
    cast = page.evaluate("window.storymotion.cast")
    assert cast["names"] == ["Anna", "Ben"]
    for member in cast["members"]:
        assert member["done"] and member["frames"] == member["nframes"] > 0, member
        assert member["label"] == member["name"] and member["rowBlocks"] == member["segments"] > 0, member
    assert cast["spacing"]["close_frames"] == 0
    rows = page.locator("#cast .cast-row")
    assert rows.count() == 2 and page.locator("#cast").is_visible() and not page.locator("#timeline").is_visible()
    # the clock runs over the longest character; the page's main character is the first
    longest = max(m["nframes"] for m in cast["members"])
    assert page.evaluate("window.storymotion.nframes") == longest
    # the other character's position at a frame is where its frames put it, and apart from the first
    page.evaluate("window.storymotion.pause()")
    page.evaluate(f"window.storymotion.seek({longest // 2})")
    page.wait_for_function(f"window.storymotion.currentFrame === {longest // 2}")
    first = page.evaluate(f"window.storymotion.frameRoot({longest // 2})")
    other = page.evaluate("window.storymotion.castRoot('Ben', window.storymotion.currentFrame)")
    assert math.dist((first[0], first[2]), (other[0], other[2])) >= 0.5
    # the other character has the main one's body (not a stick figure), posed from its own frames
    assert page.evaluate("window.storymotion.character.shown"), page.console_messages
    drawn = page.evaluate("window.storymotion.othersDrawn")
    assert drawn["Ben"]["body"] and drawn["Ben"]["visible"], drawn
    assert math.dist(drawn["Ben"]["joints"][:3], other) < 1e-3
    page.wait_for_timeout(300)
    page.screenshot(path=str(artifacts_dir / "player-cast.png"))
    errors = [m for m in page.console_messages if m.startswith(("error", "pageerror"))]
    assert not errors, errors
