"""The English pipeline's quick load (language_model.py) is the same pipeline as spaCy's own load:
the same components, the same tokenizer and the same parses; spaCy's command line and torch are
not imported by it, and both still import afterwards. In a fresh interpreter: what a process has
imported before decides what the load does."""

from __future__ import annotations

import json
import subprocess
import sys

from tests.conftest import REPO

CHECK = r"""
import hashlib, json, sys
from services.scheduler.domain.language_model import EXCLUDED, MODEL_PACKAGE, LanguageModel

texts = ["a person walks 2.0 m forward, turns left and waves twice.",
         "She can't go to the U.S. at 5 p.m.; e-mail me@x.com or see http://x.com :) ok?",
         "He jogs slowly to the ice cream stand, waits there for 3 seconds and then runs back."]
quick = LanguageModel()
docs = quick.parse_many(texts)
out = {"torch": "torch" in sys.modules, "cli": "spacy.cli" in sys.modules}

def digest(nlp, docs):
    rows = [[(t.text, t.lemma_, t.pos_, t.tag_, t.dep_, t.head.i, t.is_sent_start) for t in d] for d in docs]
    return hashlib.sha256(json.dumps(rows).encode()).hexdigest()

import spacy
full = spacy.load(MODEL_PACKAGE, exclude=list(EXCLUDED))  # spaCy's own load: the default tokenizer first
out["pipes"] = [quick.nlp.pipe_names, full.pipe_names]
out["tokenizer_equal"] = quick.nlp.tokenizer.to_bytes(exclude=["vocab"]) == full.tokenizer.to_bytes(exclude=["vocab"])
out["parses"] = [digest(quick.nlp, docs), digest(full, list(full.pipe(texts)))]
import spacy.cli
from spacy.cli.info import info
out["cli_after"] = callable(spacy.cli.setup_cli) and callable(info)
print(json.dumps(out))
"""


def test_the_quick_load_is_spacys_pipeline_without_its_command_line_or_torch():
    proc = subprocess.run([sys.executable, "-c", CHECK], capture_output=True, text=True, cwd=REPO, timeout=300)
    assert proc.returncode == 0, proc.stderr[-3000:]
    out = json.loads(proc.stdout.strip().splitlines()[-1])
    assert out["torch"] is False and out["cli"] is False
    quick, full = out["pipes"]
    assert quick == full == ["tok2vec", "tagger", "parser", "attribute_ruler", "lemmatizer"]
    assert out["tokenizer_equal"] is True
    assert out["parses"][0] == out["parses"][1]
    assert out["cli_after"] is True


def test_a_sentence_parsed_lately_is_not_parsed_again(monkeypatch):
    from services.scheduler.domain import language_model
    from services.scheduler.domain.language_model import shared_language

    language = language_model.LanguageModel()
    language._nlp = shared_language().nlp  # the loaded pipeline, a cache of its own
    texts = ["He walks to the door.", "He waves.", "He walks to the door."]
    first = language.parse_many(texts)
    assert first[0] is first[2] and [d.text for d in first] == texts
    piped: list[list[str]] = []
    real_pipe = language.nlp.pipe
    monkeypatch.setattr(language.nlp, "pipe", lambda ts, **kw: piped.append(list(ts)) or real_pipe(ts, **kw))
    again = language.parse_many(["He waves.", "He bows."])
    assert piped == [["He bows."]] and again[0] is first[1]
    monkeypatch.setattr(language_model, "PARSE_CACHE_SENTENCES", 2)
    language.parse_many(["He sits.", "He kneels."])
    assert list(language._parsed) == ["He sits.", "He kneels."]
