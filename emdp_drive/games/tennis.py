"""Tennis as an eMDP: player 1 (the near player) simulated, player 2 and the ball replayed.

A top-down court in *units*, 2 per pixel of the 80×80 frame: ``x`` to the right, ``y`` down the
screen (player 2 far at the top, player 1 near at the bottom), ``z`` the ball's height. Players
are ``PLAYER_W × PLAYER_H`` boxes given by their top-left corner and cannot cross the net.

Mechanics of one step, in order (batched over B games):

1. Players: a move shifts the player by ``MOVE`` units in one of 4 directions (clipped to its
   half); HIT starts a swing of ``SWING_STEPS`` steps if none is running (the swing counter
   counts down every step). The agent has the 5 commands up/down/left/right/hit, the
   demonstrator ALE's FIRE/UP/RIGHT/LEFT/DOWN (the same commands in another order).
2. Ball (in play): ``(x, y, z) += (vx, vy, vz)``, ``vz -= GRAVITY``; below the ground it bounces
   with restitution ``BOUNCE``. A ball crossing the net lower than ``NET_H`` is a fault.
3. Points (decided in :meth:`Tennis.play`): a first bounce outside the court or on the hitter's
   own side, or a ball leaving the screen unbounced, loses the point for the hitter; a second
   bounce or a bounced ball leaving the screen wins it. Points count as in Atari Tennis
   (0, 15, 30, 40, game; at 40-40 deuce, then advantage, and a game needs a lead of two
   points); one player serves a whole game and the serve passes at each game; a set of 6
   games won by two ends the match. After ``SERVE_WAIT`` steps the server serves into the
   opposite half.
4. A swinging player whose reach box holds an approaching ball returns it towards a target in
   the other half chosen by the player's style, on an arc that lands there.

Replayed state (``unresponsive``): ``player2`` [B, 3] (x, y, swing), ``ball`` [B, 7]
(x, y, z, vx, vy, vz, in_play 0/1), ``score`` [B, 2] int64 games won (player 1, player 2),
``points`` [B, 2] int64 points of the current game (0..3 for 0/15/30/40, 4 the advantage;
deuce is 3-3), ``server`` [B] int64 (1 or 2, who serves this game) and ``p1_hit`` [B] bool
(player 1 returned the ball in the step that led here).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import ClassVar

import numpy as np

from .. import core
from . import _paint
from ._paint import fill_sized, paint_digits
from .base import GamePort, GameRecording, map_demo_actions, play_sizes
from .render import DIGIT_FONT, Canvas

__all__ = ["MissedReturn", "Tennis", "ball_flight", "count_point", "in_reach", "player_step"]

SCREEN = 160.0  # [units]
UNITS_PER_PIXEL = 2.0
COURT_LEFT, COURT_RIGHT, COURT_TOP, COURT_BOTTOM = 36.0, 124.0, 20.0, 148.0  # court lines
NET_Y, NET_H = 84.0, 3.0
PLAYER_W, PLAYER_H = 6.0, 10.0
X_RANGE = (4.0, SCREEN - 4.0 - PLAYER_W)
P1_Y_RANGE = (NET_Y + 4.0, SCREEN - 4.0 - PLAYER_H)  # near half
P2_Y_RANGE = (4.0, NET_Y - 4.0 - PLAYER_H)  # far half
MOVE = 4.0  # [units/step]
SWING_STEPS = 4
REACH_X, REACH_Y, REACH_Z = 10.0, 8.0, 16.0  # half-sizes of the reach box, max ball height
GRAVITY, BOUNCE = 0.25, 0.7
SERVE_WAIT, SERVE_Z = 8, 14.0
SET_GAMES = 6  # games that win a set, with a lead of two
POINT_CALLS = np.array([0, 15, 30, 40, 40], np.int64)  # displayed point counts, advantage: 40

# (dx, dy, starts a swing) per agent action
AGENT_ACTIONS = ("up", "down", "left", "right", "hit")
_DX = np.array([0.0, 0.0, -MOVE, MOVE, 0.0])
_DY = np.array([-MOVE, MOVE, 0.0, 0.0, 0.0])
HIT = 4
DEMO_TO_AGENT = np.array([4, 0, 3, 2, 1], np.int64)  # FIRE, UP, RIGHT, LEFT, DOWN

COURT_GREY, LINE_GREY, NET_GREY, SHADOW_GREY, BALL_GREY = 110, 200, 60, 40, 236
P1_GREY, P2_GREY, RACKET_GREY = 170, 75, 220
P2_POINTS_X, P1_POINTS_X = 18, 54  # [px] left edge of each player's point call


def player_step(player: np.ndarray, action: np.ndarray, y_range: tuple[float, float]) -> np.ndarray:
    """Players ``[B, 3]`` (x, y [units], swing [steps left]) after agent actions ``[B]`` (0..4)."""
    swing = player[:, 2]
    start = (action == HIT) & (swing <= 0)
    swing = np.where(start, float(SWING_STEPS), np.maximum(swing - 1.0, 0.0))
    x = np.clip(player[:, 0] + _DX[action], *X_RANGE)
    y = np.clip(player[:, 1] + _DY[action], *y_range)
    return np.stack([x, y, swing], axis=1)


def in_reach(player: np.ndarray, ball: np.ndarray) -> np.ndarray:
    """[B] bool: the ball's centre is in the player's reach box and low enough to hit."""
    dx = ball[:, 0] - (player[:, 0] + PLAYER_W / 2)
    dy = ball[:, 1] - (player[:, 1] + PLAYER_H / 2)
    return (np.abs(dx) <= REACH_X) & (np.abs(dy) <= REACH_Y) & (ball[:, 2] <= REACH_Z)


def _returns(player: np.ndarray, ball: np.ndarray, towards_me: np.ndarray) -> np.ndarray:
    """[B] bool: a swinging player hits an approaching ball in play."""
    return (player[:, 2] > 0) & (ball[:, 6] > 0) & towards_me & in_reach(player, ball)


def ball_flight(ball: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One step of flight of balls ``[B, 7]``; returns ``(ball', bounced [B] bool)``.

    Balls out of play do not move.
    """
    in_play = ball[:, 6] > 0
    x, y = ball[:, 0] + ball[:, 3], ball[:, 1] + ball[:, 4]
    z, vz = ball[:, 2] + ball[:, 5], ball[:, 5] - GRAVITY
    bounced = in_play & (z < 0)
    z = np.where(bounced, -z * BOUNCE, z)
    vz = np.where(bounced, -vz * BOUNCE, vz)
    moved = np.stack([x, y, z, ball[:, 3], ball[:, 4], vz, ball[:, 6]], axis=1)
    return np.where(in_play[:, None], moved, ball), bounced


def _aim(
    ball: np.ndarray, target_x: np.ndarray, target_y: np.ndarray, speed: np.ndarray
) -> np.ndarray:
    """Velocities that carry the ball from where it is to land at the target: ``[B, 3]``."""
    steps = np.maximum(np.ceil(np.abs(target_y - ball[:, 1]) / speed), 8.0)
    vz = (GRAVITY * steps * (steps - 1) / 2 - ball[:, 2]) / steps  # z_N = 0 after N steps
    return np.stack([(target_x - ball[:, 0]) / steps, (target_y - ball[:, 1]) / steps, vz], 1)


def count_point(
    points: np.ndarray, games: np.ndarray, server: np.ndarray, winner: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Atari Tennis scoring of one step, batched: ``points`` [B, 2] (0..3 = 0/15/30/40, 4 =
    advantage), ``games`` [B, 2], ``server`` [B] (1 or 2) and ``winner`` [B] (0 no point, 1 or
    2) -> ``(points', games', server', set_won [B] bool)``.

    A game goes to the first player with 4 points and a lead of two; at 40-40 (deuce) the next
    point gives the advantage, and losing it goes back to deuce (4-4 is stored as 3-3). The
    serve passes to the other player after every game; the set is won with ``SET_GAMES`` games
    and a lead of two."""
    won = np.stack([winner == 1, winner == 2], axis=1)
    points = points + won
    lead = points[:, 0] - points[:, 1]
    game = (winner > 0) & (points.max(axis=1) >= 4) & (np.abs(lead) >= 2)
    games = games + np.stack([game & (lead > 0), game & (lead < 0)], axis=1)
    points = np.where(game[:, None], 0, points)
    back_to_deuce = points.min(axis=1) > 3
    points = points - np.where(back_to_deuce, points.min(axis=1) - 3, 0)[:, None]
    server = np.where(game, 3 - server, server)
    set_won = (games.max(axis=1) >= SET_GAMES) & (np.abs(games[:, 0] - games[:, 1]) >= 2)
    return points, games, server, set_won


@dataclass(frozen=True, slots=True)
class MissedReturn:
    """App. D termination: player 1's demonstrator returned the ball here, but the agent's
    player is not swinging with the ball in reach. ``[B]`` bool."""

    name: str = "missed_return"

    def __call__(self, transition: core.Transition) -> np.ndarray:
        agent = transition.responsive
        hit = (agent[:, 2] > 0) & in_reach(agent, transition.unresponsive["ball"])
        return np.asarray(transition.unresponsive["p1_hit"], bool) & ~hit


def _draw_frames(pixels, player1, player2, ball, score, calls, advantage, font):
    """The objects of :meth:`Tennis.draw` in one compiled pass over the batch, onto the cleared
    ``pixels`` [B, 80, 80] uint8: players ``[B, 3]`` (x, y, swing) and ``ball`` [B, 7] [units],
    ``score`` [B, 2] int64 games, ``calls`` [B, 2] int64 the displayed points (0/15/30/40),
    ``advantage`` [B, 2] bool, ``font`` the digit glyphs; the same pixels as the Canvas calls."""
    px = 1.0 / UNITS_PER_PIXEL
    w, h = int(PLAYER_W * px), int(PLAYER_H * px)
    for b in range(pixels.shape[0]):
        visible = ball[b, 6] > 0
        bx = int(np.floor((ball[b, 0] - 2.0) * px))
        if visible:
            shadow_y = int(np.floor(ball[b, 1] * px))
            fill_sized(pixels, b, bx, shadow_y, 2, 1, np.uint8(SHADOW_GREY))
        for player, grey in ((player2, np.uint8(P2_GREY)), (player1, np.uint8(P1_GREY))):
            x0 = int(np.floor(player[b, 0] * px))
            y0 = int(np.floor(player[b, 1] * px))
            racket_y = y0 if player[b, 2] > 0 else y0 + 2
            fill_sized(pixels, b, x0, y0, w, h, grey)
            fill_sized(pixels, b, x0 + w, racket_y, 1, 2, np.uint8(RACKET_GREY))
        if visible:
            ball_y = int(np.floor((ball[b, 1] - ball[b, 2] - 2.0) * px))
            fill_sized(pixels, b, bx, ball_y, 2, 2, np.uint8(BALL_GREY))
        if advantage[b, 1]:
            fill_sized(pixels, b, P2_POINTS_X, 7, 7, 1, np.uint8(P2_GREY))
        if advantage[b, 0]:
            fill_sized(pixels, b, P1_POINTS_X, 7, 7, 1, np.uint8(P1_GREY))
    paint_digits(pixels, np.clip(score[:, 1], 0, 99), font, 2, 1, np.uint8(P2_GREY), 2, 1)
    paint_digits(pixels, np.clip(score[:, 0], 0, 99), font, 70, 1, np.uint8(P1_GREY), 2, 1)
    paint_digits(pixels, calls[:, 1], font, P2_POINTS_X, 1, np.uint8(P2_GREY), 2, 1)
    paint_digits(pixels, calls[:, 0], font, P1_POINTS_X, 1, np.uint8(P1_GREY), 2, 1)


_draw_compiled = _paint.jit(_draw_frames)


class Tennis(GamePort):
    """Two-player top-down tennis; player 1 is the near (bottom) player.

    Args:
        terminate_on_miss: offer the :class:`MissedReturn` termination term (App. D).
    """

    name: ClassVar[str] = "tennis"
    agent_actions: ClassVar[tuple[str, ...]] = AGENT_ACTIONS
    demo_actions: ClassVar[tuple[str, ...]] = ("FIRE", "UP", "RIGHT", "LEFT", "DOWN")
    responsive_fields: ClassVar[tuple[str, ...]] = ("x", "y", "swing")
    distance_weights: ClassVar[tuple[float, ...]] = (1.0, 1.0, 0.5)

    def __init__(self, terminate_on_miss: bool = True) -> None:
        self.terminate_on_miss = bool(terminate_on_miss)
        canvas = Canvas(1)
        canvas.clear(COURT_GREY)
        px = 1.0 / UNITS_PER_PIXEL
        left, right = int(COURT_LEFT * px), int(COURT_RIGHT * px)
        top, bottom, net = int(COURT_TOP * px), int(COURT_BOTTOM * px), int(NET_Y * px)
        mid = (left + right) // 2
        service_far, service_near = (top + net) // 2 + 4, (net + bottom) // 2 - 4
        lines = np.array(
            [
                [left, top, right + 1, top + 1],  # far baseline
                [left, bottom, right + 1, bottom + 1],  # near baseline
                [left, top, left + 1, bottom + 1],  # side lines
                [right, top, right + 1, bottom + 1],
                [left, service_far, right + 1, service_far + 1],  # service lines
                [left, service_near, right + 1, service_near + 1],
                [mid, service_far, mid + 1, service_near + 1],  # centre service line
            ]
        )
        canvas.fill_rects(*(lines[None, :, i] for i in range(4)), LINE_GREY)
        canvas.fill_rects(left - 4, net, right + 5, net + 1, NET_GREY)
        self.background = canvas.pixels[0].copy()

    # -- kernel --------------------------------------------------------------------------------

    def step_responsive(
        self, responsive: np.ndarray, unresponsive: dict[str, np.ndarray], action: np.ndarray
    ) -> np.ndarray:
        """Player 1 ``[B, 3]`` (x, y, swing) after the agent's commands ``[B]`` (0..4)."""
        action = self.check_agent_action(action)
        return player_step(np.asarray(responsive, np.float64), action, P1_Y_RANGE)

    def demo_to_agent(self, demo_action: np.ndarray) -> np.ndarray:
        """Demonstrator actions -> agent actions; the padding -1 after a match stays -1."""
        return map_demo_actions(DEMO_TO_AGENT, self.check_demo_action(demo_action, padding=True))

    def termination_terms(self) -> list:
        return [MissedReturn()] if self.terminate_on_miss else []

    # -- demonstrators -------------------------------------------------------------------------

    @staticmethod
    def _policy(player, ball, towards_me, may_swing, style, rng, parity: int) -> np.ndarray:
        """Demonstrator actions (FIRE 0, UP 1, RIGHT 2, LEFT 3, DOWN 4) of one side, ``[B]``;
        it swings only where ``may_swing`` [B] (the ball has bounced); ``parity`` is t mod 2."""
        home_x, depth, offset, trigger, dead, lapse = style
        batch = len(player)
        centre_x = player[:, 0] + PLAYER_W / 2
        centre_y = player[:, 1] + PLAYER_H / 2
        in_play = ball[:, 6] > 0
        incoming = in_play & towards_me
        steps = np.clip(
            (centre_y - ball[:, 1]) / np.where(ball[:, 4] == 0, 1e-6, ball[:, 4]), 0, 40
        )
        intercept_x = ball[:, 0] + ball[:, 3] * steps
        target_x = np.where(incoming, intercept_x + offset, home_x)
        target_y = depth
        error_x, error_y = target_x - centre_x, target_y - centre_y
        horizontal = np.abs(error_x) >= np.abs(error_y)
        move = np.where(
            horizontal,
            np.where(error_x > 0, 2, 3),
            np.where(error_y > 0, 4, 1),
        )
        idle = np.maximum(np.abs(error_x), np.abs(error_y)) < dead
        swing = (
            incoming
            & may_swing
            & (np.abs(ball[:, 1] - centre_y) < trigger)
            & (np.abs(ball[:, 0] - centre_x) < REACH_X + 2)
            & (player[:, 2] <= 0)
        )
        # no NOOP in this action set: an idle player shuffles left and right on the spot
        shuffle = 3 if parity else 2
        action = np.where(swing, 0, np.where(idle, shuffle, move))
        return np.where(rng.random(batch) < lapse, rng.integers(0, 5, batch), action).astype(
            np.int64
        )

    @staticmethod
    def _styles(rng: np.random.Generator, batch: int, near: bool):
        depth_lo, depth_hi = (
            (P1_Y_RANGE[1] - 14, P1_Y_RANGE[1]) if near else (P2_Y_RANGE[0] + 6, 22.0)
        )
        return (
            rng.uniform(70.0, 90.0, batch),  # home x
            rng.uniform(depth_lo, depth_hi, batch) + PLAYER_H / 2,  # home depth (centre y)
            rng.uniform(-6.0, 6.0, batch),  # forehand offset
            rng.uniform(5.0, 12.0, batch),  # swing trigger distance
            rng.uniform(2.0, 5.0, batch),  # dead zone
            rng.uniform(0.02, 0.08, batch),  # lapse probability
        )

    def play(self, num_games: int, max_len: int, seed: int) -> GameRecording:
        """``num_games`` matches between two scripted players with seeded styles: each returns
        to a home spot, runs to where the ball will cross its depth (with a forehand offset),
        swings when it is close, and aims with its own spread, depth and pace."""
        batch, max_len = play_sizes("Tennis", num_games, max_len)
        rng = np.random.default_rng(seed)
        style1 = self._styles(rng, batch, near=True)
        style2 = self._styles(rng, batch, near=False)
        spread = rng.uniform(0.7, 1.3, (2, batch))  # of the court's half width
        aim_noise = rng.uniform(10.0, 20.0, (2, batch))
        pace = rng.uniform(3.5, 5.0, (2, batch))

        player1 = np.stack(
            [np.full(batch, 77.0), np.full(batch, P1_Y_RANGE[1] - 6), np.zeros(batch)], 1
        )
        player2 = np.stack(
            [np.full(batch, 77.0), np.full(batch, P2_Y_RANGE[0] + 8), np.zeros(batch)], 1
        )
        ball = np.zeros((batch, 7))
        score = np.zeros((batch, 2), np.int64)  # games
        points = np.zeros((batch, 2), np.int64)
        lengths = np.full(batch, max_len, np.int64)
        wait = np.full(batch, 2, np.int64)
        server = np.where(rng.random(batch) < 0.5, 1, 2)
        last_hitter = server.copy()
        bounces = np.zeros(batch, np.int64)
        p1_hit = np.zeros(batch, bool)

        out_p1 = np.zeros((batch, max_len, 3))
        out_p2 = np.zeros((batch, max_len, 3))
        out_ball = np.zeros((batch, max_len, 7))
        out_score = np.zeros((batch, max_len, 2), np.int64)
        out_points = np.zeros((batch, max_len, 2), np.int64)
        out_server = np.zeros((batch, max_len), np.int64)
        out_hit = np.zeros((batch, max_len), bool)
        actions = np.zeros((batch, max_len - 1), np.int64)
        half_width = (COURT_RIGHT - COURT_LEFT) / 2
        centre = (COURT_LEFT + COURT_RIGHT) / 2

        def shot(hitter: int, rows: np.ndarray, source: np.ndarray, depth_far: bool) -> np.ndarray:
            k = hitter - 1
            target_x = centre + spread[k] * half_width * rng.uniform(-1, 1, batch)
            target_x = target_x + rng.normal(0.0, 1.0, batch) * aim_noise[k]
            if depth_far:  # into the far half
                target_y = rng.uniform(COURT_TOP + 6, NET_Y - 18, batch)
            else:
                target_y = rng.uniform(NET_Y + 18, COURT_BOTTOM - 6, batch)
            target_y = target_y + rng.normal(0.0, 1.0, batch) * aim_noise[k] * 0.5
            velocity = _aim(source, target_x, target_y, pace[k])
            aimed = source.copy()
            aimed[:, 3:6] = velocity
            return np.where(rows[:, None], aimed, source)

        for t in range(max_len):
            out_p1[:, t], out_p2[:, t], out_ball[:, t] = player1, player2, ball
            out_score[:, t], out_hit[:, t] = score, p1_hit
            out_points[:, t], out_server[:, t] = points, server
            if t == max_len - 1:
                break
            # groundstrokes only: the demonstrators wait for the bounce
            bounced_once = bounces >= 1
            act1 = self._policy(player1, ball, ball[:, 4] > 0, bounced_once, style1, rng, t % 2)
            act2 = self._policy(player2, ball, ball[:, 4] < 0, bounced_once, style2, rng, t % 2)
            actions[:, t] = act1
            player1 = self.step_responsive(player1, {}, self.demo_to_agent(act1))
            player2 = player_step(player2, DEMO_TO_AGENT[act2], P2_Y_RANGE)

            old_y = ball[:, 1]
            ball, bounced = ball_flight(ball)
            in_play = ball[:, 6] > 0
            receiver = 3 - last_hitter
            side = np.where(ball[:, 1] > NET_Y, 1, 2)
            in_court = (
                (ball[:, 0] >= COURT_LEFT)
                & (ball[:, 0] < COURT_RIGHT)
                & (ball[:, 1] >= COURT_TOP)
                & (ball[:, 1] < COURT_BOTTOM)
            )
            net_fault = (
                in_play & ((old_y - NET_Y) * (ball[:, 1] - NET_Y) < 0) & (ball[:, 2] < NET_H)
            )
            first = bounced & (bounces == 0)
            fault = net_fault | (first & (~in_court | (side == last_hitter)))
            winner_shot = bounced & (bounces >= 1)
            off_screen = in_play & (
                (ball[:, 0] < 0)
                | (ball[:, 0] >= SCREEN)
                | (ball[:, 1] < 0)
                | (ball[:, 1] >= SCREEN)
            )
            winner = np.where(
                fault | (off_screen & (bounces == 0)),
                receiver,
                np.where(winner_shot | (off_screen & (bounces >= 1)), last_hitter, 0),
            )
            bounces = bounces + (bounced & (winner == 0))
            point = winner > 0
            points, score, server, set_won = count_point(points, score, server, winner)
            # the match ends with the set: the state after this step is the last one
            lengths = np.where(set_won & (lengths == max_len), t + 2, lengths)
            ball[:, 6] = np.where(point, 0.0, ball[:, 6])
            wait = np.where(point, SERVE_WAIT, wait)

            # returns (after moving; a ball that just ended a point is dead)
            live = ball[:, 6] > 0
            p1_hit = live & _returns(player1, ball, ball[:, 4] > 0)
            p2_hit = live & ~p1_hit & _returns(player2, ball, ball[:, 4] < 0)
            ball = shot(1, p1_hit, ball, depth_far=True)
            ball = shot(2, p2_hit, ball, depth_far=False)
            last_hitter = np.where(p1_hit, 1, np.where(p2_hit, 2, last_hitter))
            bounces = np.where(p1_hit | p2_hit, 0, bounces)

            # serve after the wait, from above the server's head
            wait = np.where((ball[:, 6] > 0) | point, wait, wait - 1)
            serve = (ball[:, 6] <= 0) & (wait <= 0)
            serving = np.where((server == 1)[:, None], player1, player2)
            tossed = np.zeros((batch, 7))
            tossed[:, 0] = serving[:, 0] + PLAYER_W / 2
            tossed[:, 1] = serving[:, 1] + np.where(server == 1, 0.0, PLAYER_H)
            tossed[:, 2] = SERVE_Z
            tossed[:, 6] = 1.0
            tossed = shot(1, serve & (server == 1), tossed, depth_far=True)
            tossed = shot(2, serve & (server == 2), tossed, depth_far=False)
            ball = np.where(serve[:, None], tossed, ball)
            last_hitter = np.where(serve, server, last_hitter)
            bounces = np.where(serve, 0, bounces)
        unresponsive = {
            "player2": out_p2,
            "ball": out_ball,
            "score": out_score,
            "points": out_points,
            "server": out_server,
            "p1_hit": out_hit,
        }
        # a finished match repeats its last state, with no demonstrator action (-1)
        steps = np.arange(max_len)
        last = np.minimum(steps[None, :], lengths[:, None] - 1)
        rows = np.arange(batch)[:, None]
        out_p1 = out_p1[rows, last]
        unresponsive = {key: value[rows, last] for key, value in unresponsive.items()}
        actions = np.where(steps[None, :-1] < lengths[:, None] - 1, actions, -1)
        return GameRecording(
            game=self.name,
            responsive=out_p1,
            unresponsive=unresponsive,
            lengths=lengths,
            demo_actions=actions,
            seed=seed,
        )

    # -- observations --------------------------------------------------------------------------

    @staticmethod
    def _player_rects(player: np.ndarray):
        """Body and racket ``(x0, y0, x1, y1)`` pixel bounds, each ``[B, 2]``; the racket is at
        the player's right hand, raised while swinging."""
        px = 1.0 / UNITS_PER_PIXEL
        x0 = np.floor(player[:, 0] * px).astype(np.int64)
        y0 = np.floor(player[:, 1] * px).astype(np.int64)
        w, h = int(PLAYER_W * px), int(PLAYER_H * px)
        racket_y = np.where(player[:, 2] > 0, y0, y0 + 2)
        return (
            np.stack([x0, x0 + w], 1),
            np.stack([y0, racket_y], 1),
            np.stack([x0 + w, x0 + w + 1], 1),
            np.stack([y0 + h, racket_y + 2], 1),
        )

    def _rects(self, player1, player2, ball):
        px = 1.0 / UNITS_PER_PIXEL
        p1 = self._player_rects(player1)
        p2 = self._player_rects(player2)
        bx = np.floor((ball[:, 0] - 2.0) * px).astype(np.int64)  # ball x, y are its centre
        shadow_y = np.floor(ball[:, 1] * px).astype(np.int64)
        ball_y = np.floor((ball[:, 1] - ball[:, 2] - 2.0) * px).astype(np.int64)
        obj_x0 = np.stack([bx, bx], 1)
        obj_y0 = np.stack([shadow_y, ball_y], 1)
        obj_x1 = obj_x0 + 2
        obj_y1 = np.stack([shadow_y + 1, ball_y + 2], 1)
        # order: shadow, player 2 (body, racket), player 1 (body, racket), ball
        x0 = np.concatenate([obj_x0[:, :1], p2[0], p1[0], obj_x0[:, 1:]], 1)
        y0 = np.concatenate([obj_y0[:, :1], p2[1], p1[1], obj_y0[:, 1:]], 1)
        x1 = np.concatenate([obj_x1[:, :1], p2[2], p1[2], obj_x1[:, 1:]], 1)
        y1 = np.concatenate([obj_y1[:, :1], p2[3], p1[3], obj_y1[:, 1:]], 1)
        return x0, y0, x1, y1

    def draw(
        self, canvas: Canvas, responsive: np.ndarray, unresponsive: dict[str, np.ndarray]
    ) -> None:
        """Court and net, the ball's shadow, both players with rackets, the ball (drawn ``z``
        above its shadow); the games of player 2 (left edge) and player 1 (right edge), and
        between them each player's point call (0, 15, 30, 40; a bar under the 40 marks the
        advantage)."""
        canvas.clear(self.background)
        ball = unresponsive["ball"]
        points = np.asarray(unresponsive["points"], np.int64)
        calls = np.ascontiguousarray(POINT_CALLS[np.clip(points, 0, 4)])
        advantage = np.ascontiguousarray(points == 4)
        if canvas.compiled and _draw_compiled is not None:
            _draw_compiled(
                canvas.pixels,
                np.ascontiguousarray(responsive, np.float64),
                np.ascontiguousarray(unresponsive["player2"], np.float64),
                np.ascontiguousarray(ball, np.float64),
                np.ascontiguousarray(unresponsive["score"], np.int64),
                calls,
                advantage,
                DIGIT_FONT,
            )
            return
        x0, y0, x1, y1 = self._rects(responsive, unresponsive["player2"], ball)
        visible = ball[:, 6] > 0
        on = np.ones(len(ball), bool)
        canvas.fill_rects(
            x0,
            y0,
            x1,
            y1,
            np.array(
                [SHADOW_GREY, P2_GREY, RACKET_GREY, P1_GREY, RACKET_GREY, BALL_GREY], np.uint8
            ),
            mask=np.stack([visible, on, on, on, on, visible], 1),
        )
        score = unresponsive["score"]
        canvas.draw_digits(score[:, 1], 2, 1, P2_GREY)
        canvas.draw_digits(score[:, 0], 70, 1, P1_GREY)
        canvas.draw_digits(calls[:, 1], P2_POINTS_X, 1, P2_GREY)
        canvas.draw_digits(calls[:, 0], P1_POINTS_X, 1, P1_GREY)
        batch = len(ball)
        canvas.fill_rects(
            np.broadcast_to(np.array([P2_POINTS_X, P1_POINTS_X]), (batch, 2)),
            np.full((batch, 2), 7),
            np.broadcast_to(np.array([P2_POINTS_X + 7, P1_POINTS_X + 7]), (batch, 2)),
            np.full((batch, 2), 8),
            np.array([P2_GREY, P1_GREY], np.uint8),
            mask=advantage[:, ::-1],
        )

    def expert_layer(self, agent, expert, unresponsive) -> np.ndarray:
        """Only player 1 (body and racket), drawn at the expert's state."""
        canvas = Canvas(len(expert))
        x0, y0, x1, y1 = self._player_rects(expert)
        canvas.fill_rects(x0, y0, x1, y1, np.array([P1_GREY, RACKET_GREY], np.uint8))
        return canvas.pixels

    def object_features(
        self, responsive: np.ndarray, unresponsive: dict[str, np.ndarray]
    ) -> np.ndarray:
        """``[B, 13]``: player 1 and 2 (x, y, swing), ball (x, y, z, vx, vy, vz, in_play);
        positions as ``(u - 80) / 80``, z / 40, velocities / 8, swing / SWING_STEPS."""
        half = SCREEN / 2
        p2 = unresponsive["player2"]
        ball = unresponsive["ball"]

        def player(p):
            return [(p[:, 0] - half) / half, (p[:, 1] - half) / half, p[:, 2] / SWING_STEPS]

        features = np.stack(
            [
                *player(responsive),
                *player(p2),
                (ball[:, 0] - half) / half,
                (ball[:, 1] - half) / half,
                ball[:, 2] / 40.0,
                ball[:, 3] / 8.0,
                ball[:, 4] / 8.0,
                ball[:, 5] / 8.0,
                ball[:, 6],
            ],
            axis=1,
        )
        return features.astype(np.float32)
