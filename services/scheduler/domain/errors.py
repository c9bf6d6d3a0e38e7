"""Scheduler domain errors: StageErrors (proto.v1.errors), each with a machine `type`, the
offending `field` and an HTTP `status`; the app and the CLI report `exc.envelope()`."""

from __future__ import annotations

from proto.v1.errors import StageError


class SchedulerError(StageError):
    """Base of every error a caller can cause with bad input: SchedulerError(message, field)."""

    type = "scheduler_error"
    status = 422
    # why the LLM backend gave no plan, when the embedded parser then refused the story (the
    # refusal is the rules', which a caller that asked for the LLM may need to tell apart)
    fallback: str | None = None


class EmptyStory(SchedulerError):
    type = "empty_story"


class StoryTooLong(SchedulerError):
    type = "story_too_long"
    status = 413


class InvalidScene(SchedulerError):
    type = "invalid_scene"


class UnknownLocation(SchedulerError):
    type = "unknown_location"

    def __init__(self, name: str, known: list[str], nearest: str | None, field: str = "story") -> None:
        hint = f" Did you mean '{nearest}'?" if nearest else ""
        # the open floor (a story without a scene) names no places
        places = f"Known locations: {', '.join(known)}." if known else "The scene has no named places."
        super().__init__(f"Unknown location '{name}'.{hint} {places}", field)
        self.name = name
        self.known = known
        self.nearest = nearest


class UnreachableLocation(SchedulerError):
    type = "unreachable_location"

    def __init__(self, name: str, why: str | None = None, field: str = "story") -> None:
        super().__init__(
            f"Location '{name}' {why}; nobody can reach it." if why else
            f"Location '{name}' cannot be reached from the character's position without "
            "passing through an obstacle or leaving the scene bounds.",
            field,
        )
        self.name = name
        self.why = why


class InvalidDuration(SchedulerError):
    type = "invalid_duration"


class PlanTooLarge(SchedulerError):
    type = "plan_too_large"


class InvalidRequest(SchedulerError):
    type = "validation_error"


class NoActions(SchedulerError):
    type = "no_actions"


class TooManyCharacters(SchedulerError):
    type = "too_many_characters"


class UnknownCharacter(SchedulerError):
    """A story word that should name one of its characters and names nobody ("the other" with
    one character, "him" with no man), or an interaction with someone not in the story."""

    type = "unknown_character"

    def __init__(self, name: str, known: list[str], field: str = "story") -> None:
        cast = f"The story's characters: {', '.join(known)}." if known else "The story names no character."
        super().__init__(f"'{name}' is not a character of the story. {cast}", field)
        self.name = name
        self.known = known
