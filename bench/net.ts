// (nothing) -> a free TCP port on 127.0.0.1, for the servers the bench, the film tool and the browser tests start
import { createServer } from 'node:net';

export function freePort(): Promise<number> {
  return new Promise((ok, bad) => {
    const s = createServer();
    s.once('error', bad);
    s.listen(0, '127.0.0.1', () => {
      const { port } = s.address() as { port: number };
      s.close(() => ok(port));
    });
  });
}
