"""The frametree HTTP service: one scene file served live over FastAPI and uvicorn.

Modules, each holding one thing:

* ``app``      ``create_app``: the FastAPI application and its lifespan
* ``routes``   the endpoints, request bodies, name checks
* ``store``    the live scene: committed tree for readers, one writer, group commit
* ``changes``  the writes to the file's frames (PUT, DELETE) and the events they give
* ``auth``     the guard (each route's scope, 401/403, the request's source), the
               non-loopback warning and the refusal of tokens over plain HTTP
* ``tokens``   the accepted tokens: ``--token``, the token file (parsed, reloaded)
* ``errors``   every error reply, mapped to a status in one table
* ``events``   the event broker, its resume backlog, the server-sent events stream and the
               ``Follower`` the bus bridge and the Foxglove server follow it with
* ``live``     the live frames (in memory, never in the file) and a checked batch of samples
* ``samples``  their routes: ``POST /samples`` (JSON or packed), ``/poses``, ``/snapshot``
* ``bus``      ``serve --zenoh``: the bridge to a zenoh bus (``frametree.Bus``)
* ``foxglove`` ``serve --foxglove``: a Foxglove WebSocket server of the frames
* ``rerun_live`` ``serve --rerun``: the frames, their changes and samples streamed to rerun
* ``watcher``  polling the file for outside edits
* ``viewer``   the 3-D viewer page at ``/`` and its vendored static files
* ``gate``     the Host check, HEAD, and paths that are not UTF-8, in front of every route
* ``limits``   header timeouts, connection caps and log-flood damping for uvicorn
* ``server``   ``serve``: uvicorn (with TLS when given a certificate), blocking

Edges import only public ``frametree`` names.
"""

from .app import create_app
from .server import serve

__all__ = ["create_app", "serve"]
