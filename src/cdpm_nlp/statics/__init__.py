"""The statics of sagging cables, free of solvers and files: Irvine's elastic catenary
(``cable``, Eq. 3) and its drawing (``shapes``), the pose equations of a platform on n cables
(``pose_equations``), straight-cable starts (``start``), the independent NumPy re-evaluation of a
solution for every kind (``verify``) and the physical-plausibility warnings (``plausible``)."""
