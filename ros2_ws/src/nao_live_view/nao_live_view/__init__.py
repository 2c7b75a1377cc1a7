"""nao_live_view: the live view (Foxglove WebSocket relay of the graph) and the frames it and the recorder derive."""
