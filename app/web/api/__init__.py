"""The REST API: one thin router per concern, mounted under /api by `app.web.create_app`."""
