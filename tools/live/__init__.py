"""The PC program's live views (SPEC 7): one ``LiveState`` fed by a recording or a replay, shown
by the terminal dashboard (``terminal``) and the browser page (``web``)."""


def make_views(state, view="auto", web=False, web_host="127.0.0.1", web_port=8765, stream=None):
    """The views asked for: ``view`` "terminal" (the dashboard), "plain" (lines), "none", or "auto"
    (the dashboard on a terminal, lines otherwise); ``web``: also the browser page.  Returns
    ``(views, web_view or None)``."""
    import sys
    from tools.live.terminal import PlainView, TerminalView
    stream = stream or sys.stdout
    views = []
    if view == "auto":
        view = "terminal" if stream.isatty() else "plain"
    if view == "terminal":
        views.append(TerminalView(state, stream))
    elif view == "plain":
        views.append(PlainView(state, stream))
    w = None
    if web:
        from tools.live.web import WebView
        w = WebView(state, web_host, web_port)
        views.append(w)
    return views, w
