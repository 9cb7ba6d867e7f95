"""
Courses ridden by the path-following controller: the track beside the course
============================================================================

The nonlinear benchmark bicycle rides the bundled slalom and figure of eight at 5 m/s under
the path-following LQR of ``robi.study.courses`` (steer torque; the speed held by the wheel):
the rear contact's track drawn over the course, the slalom's cones on the side they are to be
passed on, and the lateral error along the way.
"""

import matplotlib.pyplot as plt

from robi.course import preset
from robi.models import model_of
from robi.study.courses import ride
from robi.whipple.measured import measured_bicycle

bike = model_of(measured_bicycle("Benchmark"), "whipple")
fig, axes = plt.subplots(2, 2, figsize=(11, 6.5), layout="constrained",
                         gridspec_kw={"height_ratios": [2, 1]})
for col, name in enumerate(("slalom", "figure-eight")):
    course = preset(name)
    path = course.path()
    run = ride(bike, course, 5.0)
    top, err = axes[0, col], axes[1, col]
    top.plot(path.x, path.y, color="0.6", lw=6, alpha=0.4, label="course")
    top.plot(run.x_rear, run.y_rear, "k-", lw=1, label="rear contact's track")
    for cone in course.cones:
        top.plot(cone.x, cone.y, "^", color="tab:orange", ms=8)
    if name == "slalom":  # long and narrow: stretched across
        top.set_ylim(-3.0, 3.0)
    else:
        top.set_aspect("equal")
    top.invert_yaxis()  # y to the right of the start: drawn as seen from above, x forward
    top.set_xlabel("x / m (forward at the start)")
    top.set_ylabel("y / m (right)")
    top.set_title(f"{name}, 5 m/s: lateral error RMS {run.attrs['lateral_rms']:.3f} m, "
                  f"largest {run.attrs['lateral_max']:.3f} m", fontsize=9)
    top.legend(fontsize=8, loc="best")
    err.plot(run.course_s, run.lateral_error, "k-")
    err.axhspan(-course.half_width, course.half_width, color="tab:green", alpha=0.1,
                label="corridor")
    err.set_xlabel("along the course / m")
    err.set_ylabel("lateral error / m")
    err.legend(fontsize=8)
    err.grid(True, alpha=0.3)
    print(f"{name}: finished {bool(run.attrs['finished'])}, largest lateral error "
          f"{run.attrs['lateral_max']:.3f} m, peak steer torque "
          f"{run.attrs['peak_steer_torque']:.2f} N m")
