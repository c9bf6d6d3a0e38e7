"""The ground floor: what every StoryMotion process shares, importing none of the packages above it.

settings (the STORYMOTION_ settings base), server_limits (the HTTP servers' limits, stated
once), httpserver (uvicorn held to them), localnet (the loopback and bind rule, free ports),
service_auth (the stage services' token), stage_errors and stage_deadline (the stage apps'
error handlers and request deadline), text_encoder (the sentence encoder the scheduler and
retrieval share). It may import proto and motioncore only (tests/test_import_rules.py).
"""
