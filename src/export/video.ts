// A dance with its song -> one video file (a Blob), rendered offline: frame i shows the dance at t = i / fps for 1 / fps
// seconds, drawn by the caller's render(t) and encoded as it comes, so it runs as fast as the machine renders and
// encodes, not in real time. Encoding is WebCodecs through mediabunny: MP4 (H.264 + AAC) where the browser encodes
// both, else WebM (VP9, else VP8, with Opus), the first whose encoders accept the size. The picture is the render
// canvas at its own size cropped to even width and height (4:2:0 video needs both even), taken straight from the
// canvas as a VideoFrame (no copy); a canvas resized midway is letterboxed into the first size. The song starts at 0
// and is cut at the last frame's end. Without WebCodecs, MediaRecorder records the same frames in real time: a canvas
// stream plus the song played into a Web Audio stream.
import {
  type AudioCodec,
  AudioSample,
  AudioSampleSource,
  BufferTarget,
  getFirstEncodableAudioCodec,
  getFirstEncodableVideoCodec,
  Mp4OutputFormat,
  Output,
  type OutputFormat,
  QUALITY_HIGH,
  type VideoCodec,
  VideoSample,
  VideoSampleSource,
  WebMOutputFormat,
} from 'mediabunny';

/** The song as planar PCM: one Float32Array per channel, all the same length. */
export interface VideoAudio {
  channels: Float32Array[];
  sampleRate: number;
}

/** What renderVideo draws: the canvas that render(t) returns, drawn with the dance at t seconds. */
export type RenderAt = (t: number) => HTMLCanvasElement | OffscreenCanvas;

export interface VideoOptions {
  /** video frames per second (default 30) */
  fps?: number;
  /** aborting stops at the next frame; renderVideo then rejects with the signal's reason (an AbortError) */
  signal?: AbortSignal;
  /** after every frame: the share of the video done, 0..1 */
  onProgress?: (done: number) => void;
}

const DEFAULTS = { fps: 30 };
const AUDIO_CHUNK_S = 1; // the song goes to the encoder in pieces this long, ahead of the frame being drawn
// containers in order of preference, each with its video and audio codecs in order
const CONTAINERS: { format: () => OutputFormat; video: VideoCodec[]; audio: AudioCodec[] }[] = [
  { format: () => new Mp4OutputFormat({ fastStart: 'in-memory' }), video: ['avc'], audio: ['aac'] },
  { format: () => new WebMOutputFormat(), video: ['vp9', 'vp8'], audio: ['opus'] },
];
const RECORDER_TYPES = ['video/webm;codecs=vp9,opus', 'video/webm;codecs=vp8,opus', 'video/webm', 'video/mp4'];

/**
 * render(t) -> canvas, the song, its duration in seconds -> the video file. Rejects with an Error that says what is
 * missing when this browser can encode no video with sound, and with the signal's reason when aborted.
 */
export async function renderVideo(render: RenderAt, audio: VideoAudio, duration: number, options: VideoOptions = {}): Promise<Blob> {
  const { fps } = { ...DEFAULTS, ...options };
  if (!(duration > 0) || !(fps > 0)) throw new Error(`video: duration ${duration} s at ${fps} fps gives no frames`);
  if (!audio.channels.length || !(audio.sampleRate > 0)) throw new Error('video: the song has no audio samples');
  const job: Job = {
    render,
    audio,
    frames: Math.max(1, Math.round(duration * fps)),
    fps,
    signal: options.signal,
    onProgress: options.onProgress ?? (() => {}),
  };
  job.signal?.throwIfAborted();
  const first = evenSize(render(0));
  const webCodecs = typeof VideoEncoder === 'function' && typeof AudioEncoder === 'function' && typeof VideoFrame === 'function';
  const picked = webCodecs ? await pickFormat(first, fps, audio) : null;
  if (picked) return encodeOffline(job, picked);
  const recorder = typeof MediaRecorder === 'function' && typeof HTMLCanvasElement === 'function' && 'captureStream' in HTMLCanvasElement.prototype;
  if (recorder) return recordRealTime(job, first);
  if (webCodecs) throw new Error(`This browser encodes no video with sound at ${first[0]} x ${first[1]} (tried H.264 + AAC, VP9 or VP8 + Opus).`);
  throw new Error('This browser cannot make videos: it has neither WebCodecs (VideoEncoder, AudioEncoder) nor MediaRecorder.');
}

interface Job {
  render: RenderAt;
  audio: VideoAudio;
  frames: number;
  fps: number;
  signal?: AbortSignal;
  onProgress: (done: number) => void;
}

// canvas -> its size cropped to even numbers (at least 2 x 2)
const evenSize = (c: { width: number; height: number }): [number, number] => [Math.max(2, c.width - (c.width % 2)), Math.max(2, c.height - (c.height % 2))];

// rendered canvas, frame index, fps -> that frame as a VideoSample of the canvas cropped to even width and height
function frameOf(src: HTMLCanvasElement | OffscreenCanvas, i: number, fps: number): VideoSample {
  const [width, height] = evenSize(src);
  const frame = new VideoFrame(src, { timestamp: Math.round((i / fps) * 1e6), duration: Math.round(1e6 / fps), visibleRect: { x: 0, y: 0, width, height } });
  return new VideoSample(frame, { timestamp: i / fps, duration: 1 / fps });
}

// 2D context, rendered canvas, first frame's size -> the canvas copied in: cropped at the first size, scaled after a resize
function copyFrame(g: CanvasRenderingContext2D | OffscreenCanvasRenderingContext2D, src: HTMLCanvasElement | OffscreenCanvas, first: [number, number]): void {
  const [w, h] = evenSize(src);
  if (w === first[0] && h === first[1]) g.drawImage(src, 0, 0);
  else g.drawImage(src, 0, 0, first[0], first[1]);
}

interface Picked {
  format: OutputFormat;
  video: VideoCodec;
  audio: AudioCodec;
}

// video size, fps, song -> the first container whose video and audio codecs this browser encodes, or null
async function pickFormat([width, height]: [number, number], fps: number, audio: VideoAudio): Promise<Picked | null> {
  for (const c of CONTAINERS) {
    const video = await getFirstEncodableVideoCodec(c.video, { width, height, frameRate: fps, quality: QUALITY_HIGH });
    const sound = await getFirstEncodableAudioCodec(c.audio, { numberOfChannels: audio.channels.length, sampleRate: audio.sampleRate, quality: QUALITY_HIGH });
    if (video && sound) return { format: c.format(), video, audio: sound };
  }
  return null;
}

// song, first and end sample -> those samples as one planar f32 AudioSample starting at from / sampleRate
function audioPiece(audio: VideoAudio, from: number, to: number): AudioSample {
  const n = to - from,
    data = new Float32Array(n * audio.channels.length);
  audio.channels.forEach((ch, c) => data.set(ch.subarray(from, to), c * n));
  return new AudioSample({
    data,
    format: 'f32-planar',
    numberOfChannels: audio.channels.length,
    sampleRate: audio.sampleRate,
    timestamp: from / audio.sampleRate,
  });
}

// job, codecs -> every frame rendered and encoded, the song encoded alongside, muxed in memory
async function encodeOffline(job: Job, picked: Picked): Promise<Blob> {
  const output = new Output({ format: picked.format, target: new BufferTarget() });
  const video = new VideoSampleSource({ codec: picked.video, quality: QUALITY_HIGH, sizeChangeBehavior: 'contain' });
  const sound = new AudioSampleSource({ codec: picked.audio, quality: QUALITY_HIGH });
  output.addVideoTrack(video, { frameRate: job.fps });
  output.addAudioTrack(sound);
  const end = Math.min(job.audio.channels[0].length, Math.round((job.frames / job.fps) * job.audio.sampleRate));
  const step = Math.round(AUDIO_CHUNK_S * job.audio.sampleRate);
  let sent = 0; // song samples handed to the encoder so far
  try {
    await output.start();
    for (let i = 0; i < job.frames; i++) {
      job.signal?.throwIfAborted();
      const t = i / job.fps;
      // the song up to a second past this frame, so the muxer can interleave the two tracks as it goes
      while (sent < end && sent < (t + AUDIO_CHUNK_S) * job.audio.sampleRate) {
        const piece = audioPiece(job.audio, sent, Math.min(end, sent + step));
        await sound.add(piece);
        piece.close();
        sent = Math.min(end, sent + step);
      }
      const frame = frameOf(job.render(t), i, job.fps);
      try {
        await video.add(frame);
      } finally {
        frame.close();
      }
      job.onProgress((i + 1) / job.frames);
    }
    job.signal?.throwIfAborted();
    await output.finalize();
  } catch (e) {
    if (output.state !== 'finalized' && output.state !== 'canceled') await output.cancel().catch(() => {});
    throw e;
  }
  return new Blob([output.target.buffer!], { type: picked.format.mimeType });
}

// job, video size -> the frames drawn on a captured canvas at the song's clock while the song plays into the recording
async function recordRealTime(job: Job, first: [number, number]): Promise<Blob> {
  const canvas = document.createElement('canvas');
  [canvas.width, canvas.height] = first;
  const g = canvas.getContext('2d', { alpha: false })!;
  const ctx = new AudioContext({ sampleRate: job.audio.sampleRate });
  let recorder: MediaRecorder | null = null,
    track: CanvasCaptureMediaStreamTrack | null = null;
  try {
    await Promise.race([ctx.resume(), new Promise((r) => setTimeout(r, 2000))]);
    if (ctx.state !== 'running')
      throw new Error("The video is recorded while the song plays (no WebCodecs encoder here), and this browser's audio did not start.");
    const length = job.audio.channels[0].length;
    const buffer = ctx.createBuffer(job.audio.channels.length, length, job.audio.sampleRate);
    job.audio.channels.forEach((ch, c) => buffer.getChannelData(c).set(ch));
    const song = ctx.createBufferSource();
    song.buffer = buffer;
    const into = ctx.createMediaStreamDestination();
    song.connect(into);
    track = canvas.captureStream(0).getVideoTracks()[0] as CanvasCaptureMediaStreamTrack;
    const mimeType = RECORDER_TYPES.find((t) => MediaRecorder.isTypeSupported(t));
    recorder = new MediaRecorder(new MediaStream([track, ...into.stream.getAudioTracks()]), mimeType ? { mimeType } : {});
    const chunks: Blob[] = [];
    recorder.ondataavailable = (e) => {
      if (e.data.size) chunks.push(e.data);
    };
    const stopped = new Promise((r) => {
      recorder!.onstop = r;
    });
    copyFrame(g, job.render(0), first);
    recorder.start(1000);
    track.requestFrame();
    const t0 = ctx.currentTime;
    song.start();
    const seconds = job.frames / job.fps;
    for (let t = 0; t < seconds && !job.signal?.aborted; t = ctx.currentTime - t0) {
      copyFrame(g, job.render(Math.floor(t * job.fps) / job.fps), first);
      track.requestFrame();
      job.onProgress(Math.min(1, t / seconds));
      await new Promise((r) => setTimeout(r, 1000 / job.fps / 2));
    }
    song.stop();
    recorder.stop();
    await stopped;
    job.signal?.throwIfAborted();
    job.onProgress(1);
    return new Blob(chunks, { type: (recorder.mimeType || 'video/webm').split(';')[0] });
  } finally {
    if (recorder?.state === 'recording') recorder.stop();
    track?.stop();
    void ctx.close();
  }
}
