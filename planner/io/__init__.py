"""Files and figures: what planner writes (``results``, ``plots``, ``animate``) and reads back."""
