"""The optimal-control layer: a planning problem (``problem``), its transcription
(``transcription``, ``points``, ``costs``, ``terminal``, ``nlp``, ``derivatives``), the warm start
(``warm_start``), the verified plan (``plan``) and the one solve sequence (``pipeline``)."""
