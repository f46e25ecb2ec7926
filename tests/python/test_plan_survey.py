"""planning.survey.requested_frame without a robot: a CAMERA_REQUEST whose answer is lost is sent
again, and only the answer to this request is taken."""

from __future__ import annotations

from robdvt_lcm import rgbd_frame_t

from robdvt import _core
from robdvt.planning import survey
from robdvt.runtime.lcm_client import ControllerTimeout


def frame_answering(request_id: int) -> bytes:
    frame = rgbd_frame_t()
    frame.request_id = request_id
    frame.rgb = b""
    return frame.encode()


class Network:
    """A client's LCM: the camera answers the `answer_from`-th request (and first, another
    request's frame); wait_for gives up as ControllerClient.wait_for does."""

    def __init__(self, answer_from: int) -> None:
        self.answer_from, self.requests, self.handlers = answer_from, 0, {}

    def subscribe(self, channel, handler):
        self.handlers[channel] = handler
        return channel

    def unsubscribe(self, subscription):
        del self.handlers[subscription]

    def publish(self, channel, data):
        assert channel == _core.channels.CAMERA_REQUEST
        self.requests += 1
        self.handlers[_core.channels.CAMERA_RGBD](_core.channels.CAMERA_RGBD, frame_answering(99))
        if self.requests >= self.answer_from:
            self.handlers[_core.channels.CAMERA_RGBD](_core.channels.CAMERA_RGBD,
                                                      frame_answering(7))


class Client:
    def __init__(self, network: Network) -> None:
        self.lcm = network

    def wait_for(self, condition, timeout, what):
        if not condition(self):
            raise ControllerTimeout(f"controller: {what} not seen within {timeout:g} s")


def test_a_lost_answer_is_asked_for_again(monkeypatch):
    monkeypatch.setattr(survey, "CAMERA_RETRY", 0.01)
    network = Network(answer_from=3)
    frame = survey.requested_frame(Client(network), request_id=7)
    assert frame.request_id == 7 and network.requests == 3
    assert not network.handlers  # unsubscribed


def test_no_answer_at_all_is_a_named_timeout(monkeypatch):
    monkeypatch.setattr(survey, "CAMERA_TIMEOUT", 0.0)
    network = Network(answer_from=10**9)
    try:
        survey.requested_frame(Client(network), request_id=7)
    except ControllerTimeout as error:
        assert "no CAMERA_RGBD frame answered CAMERA_REQUEST 7" in str(error)
    else:
        raise AssertionError("no timeout")
    assert not network.handlers
