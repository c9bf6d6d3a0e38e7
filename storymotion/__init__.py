"""StoryMotion: the command line and the embedded assembly of every service."""
