<mujoco model="ibarm_ultrasonic_scoop scoop_work">
  <!-- The generated IBARM + ultrasonic scoop scene (one source of truth: not copied) with the
       scoop chain's working pose (README.md, item 9): elbow up and bent 45 deg, so the scoop
       has reach margin along the arm; the scoop's pose is the home pose's, 43.9 mm nearer the
       base. meshdir: the included scene's assets, relative to this file. -->
  <include file="../ultrasonic_scoop/scene.xml"/>
  <compiler meshdir="../ultrasonic_scoop/assets"/>
  <keyframe>
    <!-- qpos: yaw, pitch, elbow, scoop wrist (tool pitch 0, as home), offload slides at the
         elbow; ctrl: yaw, pitch, elbow, 30 N off-loading, wrist -->
    <key name="scoop_work" qpos="0 -0.1 0.781075963 -0.681075963 -0.002497918 0 0.0499167083"
      ctrl="0 -0.1 0.781075963 30 -0.681075963"/>
  </keyframe>
</mujoco>
