"""gripper_view replays a recording: `phri play BAG` beside it is drawn as the live chain is.
A module of its own: no simulated chain publishes beside the player here."""
import signal
import subprocess
import sys

from test.support.paths import REPO
from test.support.rosutil import NodeProcess, TestNode
from test.view.test_view_node import VIEW_READY, Watch


def test_a_recording_played_with_phri_play_is_drawn_as_the_live_chain(tmp_path):
    """`phri play BAG` beside the view: the bag's joints, true wrench and true forearm pose
    are drawn as the live topics are (a synthetic bag of the simulator: it holds its truth)."""
    bag = REPO / 'bags' / 'synthetic' / 'taislab_4f_push_x_full'
    with NodeProcess('gripper_view.node', {'foxglove_port': 0}, namespace='/gripper') as view, TestNode() as tn:
        assert view.wait_for_output(VIEW_READY, 30), view.text()
        watch = Watch(tn)
        player = subprocess.Popen([sys.executable, '-m', 'phri_live.cli', 'play', str(bag), '--loop', '--wait', '20'],
                                  cwd=REPO, stdout=subprocess.DEVNULL, stderr=subprocess.STDOUT)
        try:
            def drawn():
                if not watch.markers:
                    return set()
                return {(m.ns, m.id) for m in watch.markers[-1][1].markers}
            wanted = {('fingers', f) for f in range(4)} | {('wrench_truth', 0), ('limb_truth', 0)}
            assert tn.wait_until(lambda: wanted <= drawn(), 60), drawn()
            assert player.poll() is None         # drawn from the player's messages, while it plays
        finally:
            player.send_signal(signal.SIGINT)
            assert player.wait(30) == 0
