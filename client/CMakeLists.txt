# Thin client: capture, send, show, save.
