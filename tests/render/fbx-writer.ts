// A node tree -> FBX 7.4 bytes, ASCII or binary (the layout Autodesk's SDK writes: node records with 32-bit offsets,
// typed properties, zlib-compressed arrays, a null record closing every nested list), for the rig fixtures.
//
//   const nodes: FbxNode[] = [{ name: 'Objects', children: [{ name: 'Model', props: [{ long: 7 }, { name: 'Hips', cls: 'Model' }, 'LimbNode'] }] }];
//   fbxBytes(nodes, 'binary');
import { deflateSync } from 'node:zlib';

/** A property: a double, a string, an int32, an int64, an object's name with its class, or an array. */
export type FbxValue = number | string | { int: number } | { long: number } | { name: string; cls: string } | { ints: number[] } | { doubles: number[] };

/** One node: its name, its properties, and (when it has a block) its children. */
export interface FbxNode {
  name: string;
  props?: FbxValue[];
  children?: FbxNode[];
}

/** nodes, encoding -> the file's bytes */
export function fbxBytes(nodes: FbxNode[], encoding: 'ascii' | 'binary'): ArrayBuffer {
  return encoding === 'ascii' ? ascii(nodes) : binary(nodes);
}

// ---- ASCII: `Name: prop, prop {` ... `}`, arrays as `*N { a: ... }`, object names as "Class::Name"

const text = (v: FbxValue): string => {
  if (typeof v === 'number') return String(v);
  if (typeof v === 'string') return `"${v}"`;
  if ('int' in v) return String(v.int);
  if ('long' in v) return String(v.long);
  if ('name' in v) return `"${v.cls}::${v.name}"`;
  const a = 'ints' in v ? v.ints : v.doubles;
  return `*${a.length} {\n\ta: ${a.join(',')}\n}`;
};

function asciiNode(n: FbxNode, tabs: string): string {
  const props = (n.props ?? []).map(text).join(',').replace(/\n/g, `\n${tabs}`);
  const block = n.children ? ` {\n${n.children.map((c) => asciiNode(c, `${tabs}\t`)).join('')}${tabs}}` : '';
  return `${tabs}${n.name}: ${props}${block}\n`;
}

function ascii(nodes: FbxNode[]): ArrayBuffer {
  const head = '; FBX 7.4.0 project file\n; rig fixture of the nonstop tests\n\n';
  return new TextEncoder().encode(head + nodes.map((n) => asciiNode(n, '')).join('')).buffer as ArrayBuffer;
}

// ---- binary: "Kaydara FBX Binary  \0", 0x1a 0x00, version; records [end offset, property count, property bytes,
// name length, name, properties, children, null record]; then a null record and the zero footer

const VERSION = 7400;
const MAGIC = 'Kaydara FBX Binary  \0';
const COMPRESS_FROM = 64; // arrays of at least this many bytes are stored zlib-compressed, as exporters do

function u32(n: number): Uint8Array {
  const b = new Uint8Array(4);
  new DataView(b.buffer).setUint32(0, n, true);
  return b;
}

const ascii8 = (s: string) => new Uint8Array([...s].map((c) => c.charCodeAt(0)));

function property(v: FbxValue): Uint8Array[] {
  const scalar = (type: string, bytes: number, write: (d: DataView) => void) => {
    const b = new Uint8Array(1 + bytes);
    b[0] = type.charCodeAt(0);
    write(new DataView(b.buffer, 1));
    return [b];
  };
  const str = (s: string) => {
    const bytes = new TextEncoder().encode(s);
    return [ascii8('S'), u32(bytes.length), bytes];
  };
  if (typeof v === 'number') return scalar('D', 8, (d) => d.setFloat64(0, v, true));
  if (typeof v === 'string') return str(v);
  if ('int' in v) return scalar('I', 4, (d) => d.setInt32(0, v.int, true));
  if ('long' in v) return scalar('L', 8, (d) => d.setBigInt64(0, BigInt(v.long), true));
  if ('name' in v) return str(`${v.name}\0\x01${v.cls}`);
  const ints = 'ints' in v;
  const a = ints ? v.ints : v.doubles;
  const raw = new Uint8Array(ints ? new Int32Array(a).buffer : new Float64Array(a).buffer);
  const packed = raw.length >= COMPRESS_FROM ? new Uint8Array(deflateSync(raw)) : raw;
  return [ascii8(ints ? 'i' : 'd'), u32(a.length), u32(packed === raw ? 0 : 1), u32(packed.length), packed];
}

const NULL_RECORD = new Uint8Array(13);
const size = (parts: Uint8Array[]) => parts.reduce((s, p) => s + p.length, 0);

// node, its start offset in the file -> its record's parts
function record(n: FbxNode, start: number): Uint8Array[] {
  const props = (n.props ?? []).flatMap(property);
  const name = ascii8(n.name);
  const head = 13 + name.length + size(props);
  const kids: Uint8Array[] = [];
  for (const c of n.children ?? []) kids.push(...record(c, start + head + size(kids)));
  if (n.children) kids.push(NULL_RECORD);
  const end = start + head + size(kids);
  return [u32(end), u32(n.props?.length ?? 0), u32(size(props)), new Uint8Array([name.length]), name, ...props, ...kids];
}

function binary(nodes: FbxNode[]): ArrayBuffer {
  const parts: Uint8Array[] = [ascii8(MAGIC), new Uint8Array([0x1a, 0x00]), u32(VERSION)];
  for (const n of nodes) parts.push(...record(n, size(parts)));
  parts.push(NULL_RECORD, new Uint8Array(147)); // the footer: readers stop within its last 176 bytes
  const out = new Uint8Array(size(parts));
  let at = 0;
  for (const p of parts) {
    out.set(p, at);
    at += p.length;
  }
  return out.buffer;
}
