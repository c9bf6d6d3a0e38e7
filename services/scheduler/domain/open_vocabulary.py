"""Open vocabulary: verbs no rule knows become actions matched against the database's captions.

The rules parser knows the Bandai verbs (lexicon.py). A studio's database has its own
captions ("jump", "dribble a basketball", "do some swordplay"): the gateway sends them as the
plan's `vocabulary` (retrieval's distinct captions), and
1. each caption's leading verb (after a generic one such as "do", its first content word:
   "swordplay") in all its forms becomes a verb the parser reads (`caption_triggers`);
2. in a clause with no verb the parser knows, the word after a subject pronoun that reads
   as a verb ("she *juggles* three balls") is taken as one too (`unknown_verb`);
3. each such clause becomes an action whose phrase ("dribble a basketball", "juggle three
   balls") is matched against the captions by the sentence encoder (`CaptionMatcher`, the
   retrieval stage's model): at or above the similarity floor the segment's text is the
   nearest caption, so retrieval finds its clips exactly; below it the clause is left out
   with a warning naming the nearest captions. Without an encoder a caption verb still
   matches its captions by words, and an unknown verb is left out with a warning. Nothing is
   dropped silently.
"""

from __future__ import annotations

import hashlib
import re
from collections import OrderedDict
from collections.abc import Collection, Mapping, Sequence
from dataclasses import replace
from typing import Protocol

import numpy as np

from motiondb.captions import captions_for
from runtime.text_encoder import LazyTextModel, SentenceEncoder, text_encoder_installed
from services.scheduler.domain.lexicon import MANNER_WORDS
from services.scheduler.domain.steps import Step
from services.scheduler.domain.vocabulary import LOCOMOTION_ACTIONS, STYLES

OPEN = "open"  # Step.action of a clause whose verb no rule knows, until it is matched
DEFAULT_OPEN_ACTION_S = 3.0  # an open action's duration when the story states none, seconds
GENERIC_VERBS = frozenset({"do", "perform", "make", "have", "take", "give", "play", "practise", "practice",
                           "try", "go", "get", "start", "begin", "keep"})
# Verbs that describe rather than act: never open actions ("she looks happy", "he is tired").
NOT_ACTIONS = frozenset({
    "is", "are", "was", "were", "be", "been", "being", "am", "has", "had", "have", "seems", "seemed", "looks",
    "looked", "feels", "felt", "sees", "saw", "hears", "heard", "thinks", "thought", "knows", "knew", "wants",
    "wanted", "likes", "liked", "loves", "loved", "hopes", "hoped", "notices", "noticed", "decides", "decided",
    "remembers", "becomes", "became", "can", "could", "will", "would", "should", "must", "may", "might", "does",
    "did", "gets", "got", "says", "said", "tells", "told", "needs", "needed", "finds", "found", "watches",
    "watched", "smells", "means", "lives", "lived", "belongs", "stays", "stayed", "wonders", "wondered",
    "realizes", "realises", "arrives", "arrived", "appears", "appeared", "enjoys", "enjoyed", "begins", "began",
    "starts", "started", "stops", "stopped", "keeps", "kept", "tries", "tried", "continues", "continued",
    "finishes", "finished", "reaches", "reached", "leaves", "left", "comes", "came", "goes", "went",
    # turning on the spot: the next walk's path turns the character ("turns around and walks back")
    "turns", "turned", "turning", "turn", "faces", "faced", "spins", "spun",
})
# Adverbs and pronouns that end like a verb form ("Perhaps she juggles", "As he hops"): no verbs
S_NON_VERBS = frozenset({"perhaps", "always", "sometimes", "afterwards", "towards", "backwards", "forwards",
                       "sideways", "besides", "nowadays", "indoors", "outdoors", "upstairs", "downstairs",
                       "overseas", "whereas", "thus", "alas", "yes", "us", "his", "hers", "its", "ours",
                       "yours", "theirs", "this", "as"})
SUBJECTS = frozenset({"she", "he", "they", "i", "we", "you", "it", "someone", "everyone", "nobody"})
_STOP_WORDS = frozenset({"for", "in", "at", "by", "near", "next_to", "to", "towards", "toward", "into", "then",
                         "while", "and", "before", "after", "until", "slowly", "quickly", "again", "there",
                         "here", "once", "twice", "briefly", "happily", "sadly", "angrily"})
MAX_PHRASE_WORDS = 6
_DANGLING = frozenset({"the", "a", "an", "his", "her", "their", "its", "on", "at", "in", "to", "onto", "into", "by",
                       "near", "with", "of"})
# A phrase near a caption only through its objects or particles ("trip over" ~ "call someone
# over", "clap his hands" ~ "raise the right hand") names another action: the phrase's head
# (its verb, or a generic verb's content word) must itself be this near the caption. Measured
# with the retrieval encoder on the Bandai captions: heads of wrong matches 0.19-0.32, of right
# ones ("nod", "beckon", "lift the right arm") 0.42-1.0. A generic verb's object ("does a
# handstand") must be named by the caption itself (`_names`).
HEAD_FLOOR = 0.4
# The built-in locomotion captions are never an open action's target: the rules read those
# verbs, and a walk clip played standing would slide ("turns right" is not "walk and turn right").
LOCOMOTION_CAPTIONS = frozenset(c for a in LOCOMOTION_ACTIONS for st in STYLES for c in captions_for(a, st))
_NOT_TRIGGERS = frozenset({"a", "an", "the", "some", "someone", "person", "one", "with", "to", "and", "of"})


class CaptionMatcher(Protocol):
    def nearest_many(self, texts: Sequence[str], captions: Sequence[str], k: int) -> list[list[tuple[str, float]]]:
        """For each text, the k captions nearest to it, best first, with their cosine similarity."""
        ...


class EncoderCaptionMatcher:
    """Nearest captions by the sentence encoder (runtime.text_encoder; a LazyTextModel loads
    it on first use). The captions' embeddings
    are kept per vocabulary (a few, LRU) and the texts' embeddings too (a story's clauses
    repeat across plans of the same story, and one batch per plan is several times cheaper
    than one call per clause)."""

    def __init__(self, model: SentenceEncoder, cache_size: int = 4, text_cache_size: int = 4096) -> None:
        self.model = model
        self._vocabularies: OrderedDict[str, np.ndarray] = OrderedDict()
        self._texts: OrderedDict[str, np.ndarray] = OrderedDict()
        self._cache_size = cache_size
        self._text_cache_size = text_cache_size

    def _encode(self, texts: Sequence[str]) -> np.ndarray:
        emb = self.model.encode(list(texts), batch_size=64, normalize_embeddings=True, convert_to_numpy=True,
                                show_progress_bar=False)
        return np.asarray(emb, dtype=np.float32)

    def _text_embeddings(self, texts: Sequence[str]) -> np.ndarray:
        missing = list(dict.fromkeys(t for t in texts if t not in self._texts))
        if missing:
            for text, emb in zip(missing, self._encode(missing), strict=True):
                self._texts[text] = emb
        for text in texts:
            self._texts.move_to_end(text)
        while len(self._texts) > self._text_cache_size:
            self._texts.popitem(last=False)
        return np.stack([self._texts[t] for t in texts])

    def nearest_many(self, texts: Sequence[str], captions: Sequence[str], k: int) -> list[list[tuple[str, float]]]:
        if not texts:
            return []
        key = hashlib.sha1("\n".join(captions).encode()).hexdigest()
        emb = self._vocabularies.get(key)
        if emb is None:
            emb = self._vocabularies[key] = self._encode(captions)
            while len(self._vocabularies) > self._cache_size:
                self._vocabularies.popitem(last=False)
        # einsum, not BLAS: OpenBLAS splits even this small product over its threads, and their
        # spin-wait afterwards cost several times the rest of a plan's CPU on a busy 2-core
        # machine; each row is summed the same way whichever texts share the batch
        sims = np.einsum("td,cd->tc", self._text_embeddings(texts), emb)  # (texts, captions)
        out = []
        for row in sims:
            order = np.argsort(-row, kind="stable")[:k]
            out.append([(captions[i], float(row[i])) for i in order])
        return out


def lazy_encoder_matcher() -> EncoderCaptionMatcher | None:
    """The open vocabulary's matcher over the shared sentence encoder (runtime.text_encoder),
    loaded on the first clause that needs it; None where the encoder is not installed (a
    scheduler image without it plans with the grammar's verbs only)."""
    if not text_encoder_installed():
        return None
    return EncoderCaptionMatcher(LazyTextModel())


def verb_forms(verb: str) -> set[str]:
    """'jump' -> {jump, jumps, jumping, jumped}; 'dribble' -> {..., dribbling, dribbled}; 'carry' -> carries."""
    forms = {verb, verb + "s"} | ({verb + "d", verb[:-1] + "ing"} if verb.endswith("e") else
                                   {verb + "ing", verb + "ed"})
    if verb.endswith(("s", "sh", "ch", "x", "z", "o")):
        forms.add(verb + "es")
    if verb.endswith("y") and len(verb) > 2 and verb[-2] not in "aeiou":
        forms |= {verb[:-1] + "ies", verb[:-1] + "ied"}
    if re.fullmatch(r"[a-z]*[^aeiou][aeiou][bdgklmnprt]", verb):
        forms |= {verb + verb[-1] + "ing", verb + verb[-1] + "ed"}
    return forms


def base_form(word: str) -> str:
    """A guess at the bare verb: 'juggles' -> 'juggle', 'carries' -> 'carry', 'hopped' -> 'hop'."""
    for suffix, repl in (("ies", "y"), ("ied", "y"), ("sses", "ss"), ("shes", "sh"), ("ches", "ch"), ("xes", "x")):
        if word.endswith(suffix) and len(word) > len(suffix) + 1:
            return word[: -len(suffix)] + repl
    for suffix in ("ing", "ed"):
        if word.endswith(suffix) and len(word) > len(suffix) + 2:
            stem = word[: -len(suffix)]
            if len(stem) > 2 and stem[-1] == stem[-2] and stem[-1] not in "ls":
                return stem[:-1]
            return stem + "e" if re.search(r"[^aeiou][aeiou][cvz]$|[^aeiou](bl|dl|gl|kl|pl|tl|zl)$", stem) else stem
    if word.endswith("s") and not word.endswith("ss") and len(word) > 3:
        return word[:-1]
    return word


def caption_triggers(vocabulary: Sequence[str]) -> dict[str, str]:
    """Word form -> trigger word for every caption: its leading verb ('dribble a basketball' ->
    dribble), or after a generic verb its first content word ('do some swordplay' -> swordplay)."""
    out: dict[str, str] = {}
    for caption in vocabulary:
        words = re.findall(r"[a-z']+", caption.lower())
        if not words:
            continue
        if words[0] in _NOT_TRIGGERS:  # "a happy person walks": a description, not an imperative
            continue
        if words[0] in GENERIC_VERBS:
            content = next((w for w in words[1:] if w not in ("a", "an", "the", "some", "his", "her", "their")),
                           None)
            if content and content not in _NOT_TRIGGERS and len(content) > 2:
                out.setdefault(content, content)
            continue
        for form in verb_forms(words[0]):
            out.setdefault(form, words[0])
    return out


def _never_verb(tok: str) -> bool:
    """Manner and style words ('tired', 'exhausted', 'nervous'), adjectives in -ous ('furious')
    and adverbs that end in -s ('perhaps'): they read like 'walked' or 'juggles' but are no verbs."""
    return tok in MANNER_WORDS or tok in S_NON_VERBS or tok.endswith(("ous", "ly"))


def unknown_verb(tokens: Sequence[str], mask: Sequence[bool], known: Collection[str]) -> int | None:
    """Position of a verb no rule knows in a clause with none known: the word after a subject
    pronoun (or the clause's first word) that reads as a verb, else None."""
    for i, tok in enumerate(tokens):
        if mask[i] or tok in NOT_ACTIONS or tok in known or not tok.isalpha() or _never_verb(tok):
            continue
        after_subject = i > 0 and tokens[i - 1] in SUBJECTS
        if (after_subject or i == 0) and (tok.endswith(("s", "ed")) and not tok.endswith("ss")):
            return i
    return None


def open_phrase(tokens: Sequence[str], pos: int, hi: int, mask: Sequence[bool], lemma: str) -> str:
    """The clause as a caption would say it: 'dribbles a basketball for 5 seconds' -> 'dribble a
    basketball'; a generic verb before a trigger noun is kept ('does some swordplay' -> 'do some
    swordplay')."""
    start = pos
    for j in range(pos - 1, max(-1, pos - 4), -1):
        if base_form(tokens[j]) in GENERIC_VERBS or tokens[j] in ("does", "did", "doing"):
            start = j
            break
    words = ["do" if tokens[start] in ("does", "did", "doing") else base_form(tokens[start])] if start < pos else []
    words += [lemma if lemma != tokens[pos] or start < pos else base_form(tokens[pos])]
    for j in range(start + 1, hi):
        if j == pos:
            continue
        if mask[j] or tokens[j] in _STOP_WORDS or tokens[j][0].isdigit() or len(words) >= MAX_PHRASE_WORDS:
            break
        if j > pos or start < pos:
            words.append(tokens[j])
    while len(words) > 1 and words[-1] in _DANGLING:  # "sits on the sofa" -> 'sit' (the place is masked)
        words.pop()
    return " ".join(words)


def action_name(caption: str) -> str:
    """The plan's `action` for a caption: 'dribble a basketball' -> 'dribble-a-basketball'."""
    return re.sub(r"[^a-z0-9]+", "-", caption.lower()).strip("-")[:60] or OPEN


def _lexical(text: str, captions: Sequence[str], triggers: Mapping[str, str]) -> str | None:
    words = set(text.split())
    lemma = next((triggers[w] for w in text.split() if w in triggers), None)
    if lemma is None:
        return None
    having = [c for c in captions if lemma in caption_triggers([c]).values()]
    return max(having, key=lambda c: len(words & set(c.lower().split())), default=None)


def phrase_head(phrase: str) -> str:
    """The word of an open phrase that names its action: the verb ('trip over' -> trip), or
    after a generic verb its first content word ('do some swordplay' -> swordplay)."""
    words = phrase.split()
    if len(words) > 1 and words[0] in GENERIC_VERBS:
        content = [w for w in words[1:] if w not in ("a", "an", "the", "some", "his", "her", "their")]
        return content[0] if content else words[0]
    return words[0] if words else phrase


def _names(caption: str, noun: str) -> bool:
    """Whether a caption names a motion noun ('do a handstand' names 'handstand'). A noun such as
    'handstand' or 'cartwheel' is one figure; the sentence encoder scores a lone noun through its
    sub-words ('handstand' is 0.54 from 'raise both hands', by 'hand'), so such a noun is matched
    by its word, not by similarity."""
    stem = base_form(noun)
    return any(base_form(w) == stem for w in re.findall(r"[a-z]+", caption.lower()))


def resolve_open_steps(steps: list[Step], vocabulary: Sequence[str], matcher: CaptionMatcher | None,
                       floor: float) -> tuple[list[Step], list[str]]:
    """Match each open step's phrase to a caption (kept with that caption as its text) or leave
    it out with a warning naming the nearest captions."""
    out: list[Step] = []
    warnings: list[str] = []
    if any(step.action == OPEN for step in steps):
        vocabulary = [c for c in vocabulary if c not in LOCOMOTION_CAPTIONS]
    triggers = caption_triggers(vocabulary)
    asked = [s.text or s.source for s in steps if s.action == OPEN and (s.text or s.source) not in vocabulary]
    heads = list(dict.fromkeys(phrase_head(t) for t in asked))
    # one call for the phrases and their heads; each head's similarity to every caption
    nearest = matcher.nearest_many(asked + heads, vocabulary, len(vocabulary)) if matcher and vocabulary and asked \
        else []
    found = {t: row[:3] for t, row in zip(asked, nearest, strict=False)}
    head_sims = {h: dict(row) for h, row in zip(heads, nearest[len(asked):], strict=False)}
    for step in steps:
        if step.layer is not None and step.layer.action == OPEN:  # "walks while juggling": the layer's phrase
            layers, lost = resolve_open_steps([step.layer], vocabulary, matcher, floor)
            warnings.extend(lost)
            step = replace(step, layer=layers[0] if layers else None)
        if step.action != OPEN:
            out.append(step)
            continue
        text = step.text or step.source
        clause = step.source or text
        if text in vocabulary:  # a caption already (the LLM chose it)
            out.append(replace(step, action=action_name(text), text=text))
            continue
        if matcher is not None and vocabulary:
            near = found[text]
            best, sim = near[0]
            head = phrase_head(text)
            head_sim = head_sims[head].get(best, 0.0)
            same_verb = head in caption_triggers([best]).values()
            nominal = head != text.split()[0]  # a generic verb's object names the action ("do a handstand")
            if sim >= floor and (same_verb or (_names(best, head) if nominal else head_sim >= HEAD_FLOOR)):
                out.append(replace(step, action=action_name(best), text=best))
                continue
            if step.location is not None:  # "sits on the sofa": to the sofa at least, the sitting named
                out.append(Step("locomotion", "walk", step.style, step.location, source=clause, span=step.span))
            named = ", ".join(f"'{c}' {s:.2f}" for c, s in near)
            if sim < floor:
                why = ""
            elif nominal:
                why = f"; '{head}' names a motion that '{best}' does not name"
            else:
                why = f"; '{head}' itself is only {head_sim:.2f} near '{best}' (at least {HEAD_FLOOR:.2f})"
            warnings.append(f"'{clause}' left out: no motion caption is near '{text}' (nearest: {named}; "
                            f"the floor is {floor:.2f}{why}).")
            continue
        caption = _lexical(text, vocabulary, triggers)
        if caption is not None:
            out.append(replace(step, action=action_name(caption), text=caption))
        else:
            if step.location is not None:
                out.append(Step("locomotion", "walk", step.style, step.location, source=clause, span=step.span))
            warnings.append(f"'{clause}' left out: no action known for '{text}', and no sentence encoder to "
                            "compare it with the database's captions.")
    return out, list(dict.fromkeys(warnings))  # a repeated clause ("jumps 4 times") is named once
