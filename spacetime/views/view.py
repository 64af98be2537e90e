"""The motion in 3-D: the model's URDF visuals played along a results trajectory with meshcat. The
names of the views, each from its file: `motion` (the frames), `scene` (the meshcat scene),
`page` (a standalone HTML page), `live` (a live viewer and its server); a walker's steps are
`spacetime.walking.animation`, played through the system's `animate` hook.

Two ways to see it, one scene:
- `live_view(results)`: a live meshcat viewer. It starts a meshcat server listening on 127.0.0.1 only
  (`spacetime.views.meshcat_server`; the first free port from `port` up) or attaches to a running one
  (`zmq_url`), draws the scene and returns a `LiveView` whose `url` is the page to open.
- `animation_html(results)`: one standalone HTML page, meshcat's viewer script inlined and the
  scene's commands embedded, that plays without a server or a network.

The scene: every visual element of the URDF (`spacetime.views.visuals`: boxes, cylinders,
spheres, STL/OBJ/DAE meshes with `package://` paths resolved through the model's folders,
ROS_PACKAGE_PATH and example-robot-data, a missing mesh drawn as its link's inertia box; a stick
figure for a model without a URDF), animated in real time with meshcat's controls (Open Controls > Animations:
play, pause, reset, time scrubber, time scale). Joint torques are discs centred on each actuated
revolute joint, in the plane the joint turns in: red for a positive torque (about the joint axis,
on the child link), blue for a negative one, radius proportional to |tau| (`DISC_RADIUS` at the
largest torque, or at `DISC_TORQUE` N m when all torques are smaller, so numerical noise stays
invisible). A walker walks down its slope (drawn as a plank) for `steps` consecutive steps of its
periodic gait: at each heel strike the legs swap roles through the walker's relabel map, and the
new stance foot, at the landing point, stays pinned until the next strike. Coordinates: the slope
frame (x down the slope, z normal to it), turned by the slope angle about y so that world z is up.
The camera looks at the sagittal (x, z) plane from -y. Contact forces are green arrows (a
legend arrow of a round force gives the scale in N per m) and friction cones open at each
contact's coefficient (`spacetime.views.scene`).
"""

from spacetime.views.live import LiveView, live_view, open_in_browser, start_server  # noqa: F401
from spacetime.views.motion import FPS, Motion, check_steps, motion  # noqa: F401
from spacetime.views.page import animation_html, animation_page  # noqa: F401
from spacetime.views.scene import draw  # noqa: F401
