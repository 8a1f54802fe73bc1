"""Launch the simulated arm, the posture controller, the simulated person and the recorder.

    ros2 launch lwa4_posture_control demo.launch.py [mode:=realtime|lockstep]
        [objective:=minimize_force|maximize_force|minimize_effective_mass|none]
        [duration:=0.0] [record:=true] [bag:=lwa4_demo_bag] [live:=none|bridge|server]

live:=bridge adds robot_state_publisher (/tf from /joint_states) and foxglove_bridge on
127.0.0.1:8765; live:=server adds this package's foxglove_server instead (the PyPI path's
viewer). Either way open ws://127.0.0.1:8765 in Foxglove with config/foxglove_layout.json.

Parameters come from the package's config/*.yaml; the launch arguments override them. The
loops run at SCHED_FIFO 50 and the recorder at 20 (their realtime_priority defaults, as with
`ros2 run`); mode:=lockstep gives the controller and the recorder realtime_priority 0 (sim_arm
asks for nothing in lockstep), as `lwa4 demo --mode lockstep` does.
(`lwa4 demo` starts the same executables as processes where `ros2 launch` is unavailable.)
"""

import os

from ament_index_python.packages import get_package_share_directory
from launch import LaunchDescription
from launch.actions import DeclareLaunchArgument, EmitEvent, OpaqueFunction, RegisterEventHandler
from launch.conditions import IfCondition, LaunchConfigurationEquals
from launch.event_handlers import OnProcessExit
from launch.events import Shutdown
from launch.substitutions import LaunchConfiguration
from launch_ros.actions import Node
from launch_ros.parameter_descriptions import ParameterValue
from lwa4_posture_control.nodes.scheduling import LOCKSTEP_PARAMETERS

PACKAGE = 'lwa4_posture_control'


def _config(name):
    return os.path.join(get_package_share_directory(PACKAGE), 'config', name)


def _urdf_text():
    path = os.path.join(get_package_share_directory(PACKAGE), 'urdf', 'lwa4d.urdf')
    with open(path) as stream:
        return stream.read()


def _controller_and_recorder(context):
    """posture_controller and the recorder; lockstep: normal scheduling (LOCKSTEP_PARAMETERS)."""
    lockstep = LaunchConfiguration('mode').perform(context) == 'lockstep'
    scheduling = [LOCKSTEP_PARAMETERS] if lockstep else []
    controller = Node(
        package=PACKAGE, executable='posture_controller', name='posture_controller',
        output='screen',
        parameters=[_config('posture_controller.yaml'),
                    {'objective': LaunchConfiguration('objective')}] + scheduling)
    recorder = Node(
        package=PACKAGE, executable='recorder', name='recorder', output='screen',
        parameters=[_config('recorder.yaml'), {'output': LaunchConfiguration('bag')}] + scheduling,
        condition=IfCondition(LaunchConfiguration('record')))
    return [recorder, controller]


def generate_launch_description():
    mode = LaunchConfiguration('mode')
    duration = LaunchConfiguration('duration')

    sim_arm = Node(
        package=PACKAGE, executable='sim_arm', name='sim_arm', output='screen',
        parameters=[_config('sim_arm.yaml'),
                    # a double (the schema's type) also for duration:=10 on the command line
                    {'mode': mode, 'duration': ParameterValue(duration, value_type=float)}])
    human = Node(
        package=PACKAGE, executable='human_publisher', name='human_publisher', output='screen',
        parameters=[_config('human_publisher.yaml')])
    # the live view, ROS install: the standard nodes; PyPI-style: our foxglove_server
    state_publisher = Node(
        package='robot_state_publisher', executable='robot_state_publisher',
        name='robot_state_publisher', output='screen',
        parameters=[{'robot_description': _urdf_text()}],
        condition=LaunchConfigurationEquals('live', 'bridge'))
    bridge = Node(
        package='foxglove_bridge', executable='foxglove_bridge', name='foxglove_bridge',
        output='screen', parameters=[{'address': '127.0.0.1', 'port': 8765}],
        condition=LaunchConfigurationEquals('live', 'bridge'))
    live_server = Node(
        package=PACKAGE, executable='foxglove_server', name='foxglove_server', output='screen',
        parameters=[_config('foxglove_server.yaml')],
        condition=LaunchConfigurationEquals('live', 'server'))

    return LaunchDescription([
        DeclareLaunchArgument('mode', default_value='realtime',
                              description='sim_arm mode: realtime | lockstep'),
        DeclareLaunchArgument('objective', default_value='minimize_force',
                              description='minimize_force | maximize_force | '
                                          'minimize_effective_mass | none'),
        DeclareLaunchArgument('duration', default_value='0.0',
                              description='simulated seconds before sim_arm exits (0 = forever)'),
        DeclareLaunchArgument('record', default_value='true',
                              description='start the recorder (rosbag2 MCAP)'),
        DeclareLaunchArgument('bag', default_value='lwa4_demo_bag',
                              description='bag directory the recorder writes'),
        DeclareLaunchArgument('live', default_value='none',
                              description='live view: none | bridge (robot_state_publisher + '
                                          'foxglove_bridge) | server (foxglove_server)'),
        state_publisher,
        bridge,
        live_server,
        OpaqueFunction(function=_controller_and_recorder),
        human,
        sim_arm,
        # The run ends when the simulation does (duration > 0): stop everything else.
        RegisterEventHandler(OnProcessExit(target_action=sim_arm,
                                           on_exit=[EmitEvent(event=Shutdown(reason='sim_arm exited'))])),
    ])
