from pipeline.gait.summary import format_gait_summary


def test_format_gait_summary():
    summary = {"step": [0.0, 0.17, 0.2, 0.17], "duration_s": 3.38, "ticks": 677, "max_zmp_tracking_error_m": 0.0032641,
               "max_ik_residual": 3.92e-7, "ik_converged": False, "ik_iterations": 3, "max_com_error_m": 1e-7,
               "max_overreach_m": 0.0, "final_left_sole_m": [0.2, 0.17, 0.0], "final_right_sole_m": [0.0, 0.0, 0.0],
               "final_com_m": [0.1, 0.085, 0.8767], "final_com_speed_m_s": 0.0033, "saved_to": "x.h5"}
    lines = format_gait_summary(summary).splitlines()
    assert lines[0] == "step (xs, ys, xe, ye) = (+0.000, +0.170, +0.200, +0.170) m"
    assert lines[1] == "duration            3.380 s (677 ticks)"
    assert lines[2].startswith("max ZMP tracking    3.264 mm")
    assert "NOT reached" in lines[3] and "3 CoM iterations" in lines[3]
    assert lines[-2] == "final CoM           (+0.1000, +0.0850, +0.8767) m, speed 3.30 mm/s"
    assert lines[-1] == "saved to            x.h5"
